"""Process layouts of the lockstep pair, and orphan-free shutdown (fleet.sh, separate processes):

- ``--layout split`` (sim_node + controller_container, the exchange over DDS) and the
  default ``--layout composed`` (both nodes in one lockstep_fleet process, the
  exchange handed over in-process) fly the very same states, step by step;
- a fleet.sh killed with SIGKILL leaves no node running (PR_SET_PDEATHSIG).

A small field (one pass) and a few seconds of sim time keep it short.
"""

from __future__ import annotations

import os
import shutil
import signal
import time
from pathlib import Path

import fleet_run  # tests/conftest.py puts tests/ on sys.path
import pytest
import yaml

from agri_bringup.fleet import DEFAULT_PARAMS_FILE
from agri_common.cdr import decode_fleet_state
from agri_common.launch import process_running

pytestmark = pytest.mark.graph

SIM_TIME_S = 4.0
WATCHER = "layout_watch"



def _gated_params(directory: Path) -> Path:
    """fleet.yaml with the sim's start gate on this test's watcher: state 0 waits until it listens
    (DDS discovery on a loaded machine has matched it ~1500 steps late, and missed whole runs)."""
    doc = yaml.safe_load(DEFAULT_PARAMS_FILE.read_text(encoding="utf-8"))
    doc["sim"]["ros__parameters"]["wait_for_subscribers"] = [WATCHER]
    doc["sim"]["ros__parameters"]["wait_for_subscribers_timeout_s"] = 120.0
    path = directory / "fleet_gated.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


def _fly_and_watch(out: Path, field: Path, layout: str) -> tuple[object, dict[int, list[tuple[float, ...]]]]:
    """Run fleet.sh (no recorder) while this process takes every /fleet/state (raw, drained each turn):
    step -> every drone's 12 kinematic values. The sim waits for this watcher before state 0."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from agri_msgs.msg import FleetState

    states: dict[int, list[tuple[float, ...]]] = {}
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node(WATCHER, context=ctx)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        sub = node.create_subscription(FleetState, "/fleet/state", lambda _: None, qos, raw=True)
        out.mkdir(parents=True, exist_ok=True)
        proc = fleet_run.start_fleet(out, "--field", str(field), "--layout", layout, "--max-sim-time", str(SIM_TIME_S),
                                     "--params", str(_gated_params(out)), record=False)
        deadline = time.monotonic() + 240.0
        while proc.poll() is None and time.monotonic() < deadline:
            while (got := sub.handle.take_message(sub.msg_type, True)) is not None:
                step, recs = decode_fleet_state(got[0])
                states[step] = [(*r.state.position_m, *r.state.velocity_mps, *r.state.attitude_rad,
                                 *r.state.body_rate_radps) for r in recs]
            time.sleep(0.002)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
        text, _ = proc.communicate(timeout=60.0)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    return fleet_run.FleetRun(out, proc.returncode, text), states



def test_split_and_composed_layouts_fly_the_same_states(tmp_path: Path) -> None:
    field = fleet_run.small_field(tmp_path)
    states = {}
    for layout in ("split", "composed"):
        run, states[layout] = _fly_and_watch(tmp_path / layout, field, layout)
        assert run.returncode == 0, run.output[-3000:]  # type: ignore[attr-defined]
        assert run.summary()["outcome"] == "time_limit"  # type: ignore[attr-defined]
        names = {p.stem for p in run.logs.glob("*.log")}  # type: ignore[attr-defined]
        assert ({"sim", "controller_container"} <= names) == (layout == "split"), names
        assert ("lockstep_fleet" in names) == (layout == "composed"), names
    common = sorted(set(states["split"]) & set(states["composed"]))
    # The start gate makes the watcher see state 0 on; a watcher in Python can still fall behind the
    # composed layout's ~2000 steps/s on a loaded machine (its reader keeps 1000 samples): compare
    # every step both runs saw, and ask for many of them, spread over the run.
    steps = SIM_TIME_S * 100
    assert common[:1] == [0], "both watchers saw state 0 (the start gate)"
    assert len(common) >= steps * 0.25, f"only {len(common)} of {steps:.0f} steps seen in both runs"
    assert common[-1] >= steps * 0.8, "steps near the end of the run were compared"
    moved = 0
    for k in common:
        assert states["split"][k] == states["composed"][k], f"step {k} differs between the layouts"
        moved += states["split"][k] != states["split"][common[0]]
    assert moved > 0, "the drones moved (take-off), so equality is not trivial"


@pytest.mark.skipif(shutil.which("setpriv") is None, reason="util-linux setpriv not installed")
def test_killed_fleet_script_leaves_no_node_running(tmp_path: Path) -> None:
    field = fleet_run.small_field(tmp_path)
    out = tmp_path / "run"
    proc = fleet_run.start_fleet(out, "--field", str(field), "--no-exit", record=False)
    pids: dict[str, int] = {}
    try:
        mission_log = out / "logs" / "mission.log"
        deadline = time.monotonic() + 120.0
        while not (mission_log.exists() and "progress" in mission_log.read_text(errors="replace")):
            assert time.monotonic() < deadline, "mission_node never reported progress"
            time.sleep(0.2)
        pids = {p.stem: int(p.read_text()) for p in (out / "logs").glob("*.pid")}
        assert {"lockstep_fleet", "mission", "planner", "formation"} <= set(pids), pids
        assert all(process_running(pid) for pid in pids.values())
        os.kill(proc.pid, signal.SIGKILL)  # fleet.sh gets no chance to stop its nodes
        proc.wait(timeout=10.0)
        deadline = time.monotonic() + 30.0
        while any(process_running(pid) for pid in pids.values()) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not [name for name, pid in pids.items() if process_running(pid)], "nodes outlived the killed fleet.sh"
    finally:
        for pid in pids.values():
            if process_running(pid):
                os.kill(pid, signal.SIGKILL)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
