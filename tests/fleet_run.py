"""Helpers of the fleet graph tests: run ``scripts/fleet.sh`` into a directory, and
replay a recorded run offline through the same cores (imported by path)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agri_bringup.fleet import homes_m
from agri_common.launch import WORKSPACE_ROOT

FLEET_SH = WORKSPACE_ROOT / "src" / "agri_bringup" / "scripts" / "fleet.sh"
SMALL_FIELD = """\
name: small-test-field
keepout_margin_m: 1.0
boundary: [[0, 0], [60, 0], [60, 30], [0, 30]]
obstacles: []
"""
"""A 60 x 30 m field without obstacles: one pass, so the graph tests that need no paper field stay short."""


def small_field(directory: Path) -> Path:
    """Write :data:`SMALL_FIELD` into ``directory``; returns the file."""
    path = directory / "small.yaml"
    path.write_text(SMALL_FIELD, encoding="utf-8")
    return path


@dataclass(frozen=True)
class FleetRun:
    """What one fleet.sh run left behind."""

    out: Path
    returncode: int
    output: str

    @property
    def bag(self) -> Path:
        return self.out / "bag"

    @property
    def logs(self) -> Path:
        return self.out / "logs"

    def summary(self) -> dict[str, Any]:
        path = self.out / "summary.json"
        return dict(json.loads(path.read_text())) if path.exists() else {}

    def log(self, name: str) -> str:
        path = self.logs / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""


def start_fleet(out: Path, *args: str, record: bool = True) -> subprocess.Popen[str]:
    """Start fleet.sh (its own process group) writing bag, logs and summary under ``out``."""
    argv = [str(FLEET_SH), "--log-dir", str(out / "logs"), "--summary", str(out / "summary.json"), *args]
    if record:
        argv += ["--bag", str(out / "bag")]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ), start_new_session=True)


def run_fleet(out: Path, *args: str, timeout_s: float = 300.0) -> FleetRun:
    """Run fleet.sh to its end (kills it after ``timeout_s``)."""
    proc = start_fleet(out, *args)
    try:
        text, _ = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGTERM)
        text, _ = proc.communicate(timeout=60)
        text += f"\n(test: fleet.sh killed after {timeout_s} s)"
    return FleetRun(out, proc.returncode, text)


def replay_offline(references: list[Any], n_steps: int, seed: int) -> np.ndarray:
    """(n_steps + 1, n, 3) positions of the same mission flown by the cores alone.

    The sim core as sim_node builds it (fleet.yaml: default vehicle, default
    disturbances with ``seed``, the launcher's homes), one ControllerRuntime per
    drone as controller_container builds it (default parameters = fleet.yaml's),
    and the lockstep call order of ``agri_sim.runner.run_lockstep``. The runtime
    (not a bare controller) is used because it owns the reference timing and the
    touchdown law that the graph runs.
    """
    from agri_common.vehicle import VehicleParams
    from agri_sim.disturbance import DisturbanceConfig
    from agri_sim.fleet import FleetSim, SimConfig
    from agri_smc_controller.params import build_settings
    from agri_smc_controller.runtime import ControllerRuntime

    n = len(references)
    sim = FleetSim(VehicleParams(), DisturbanceConfig(seed=seed), n, homes_m(n),
                   config=SimConfig(control_rate_hz=100.0, integration_rate_hz=1000.0),
                   initial_yaw_rad=np.zeros(n))
    settings = build_settings({})
    runtimes = [ControllerRuntime(i, settings.make_controller(), settings.runtime) for i in range(n)]
    for rt, (traj, stamp_s) in zip(runtimes, references, strict=True):
        rt.set_reference(traj, stamp_s)
    out = np.empty((n_steps + 1, n, 3))
    for k in range(n_steps + 1):
        out[k] = sim.state_array()[:, 0:3]
        if k == n_steps:
            break
        t_k = sim.t_s
        cmds = [rt.on_state(k, t_k, s) for rt, s in zip(runtimes, sim.states(), strict=True)]
        sim.step(cmds)
    return out
