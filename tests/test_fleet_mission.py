"""Integration: the whole graph as separate processes (fleet.sh), 5 drones, lockstep,
the paper's simulation field, recorded to MCAP; the bag must hold every step and show a
complete, accurate, safe mission that the offline cores reproduce to 1e-6 m."""

from __future__ import annotations

import fleet_run  # tests/conftest.py puts tests/ on sys.path
import numpy as np
import pytest

from agri_analysis.mission_data import MissionData, load_mission
from agri_analysis.report import MissionReport, build_report

pytestmark = pytest.mark.graph

SEED = 0
SPRAY_RADIUS_M = 3.0
RESOLUTION_M = 0.25



@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> object:
    result = fleet_run.run_fleet(tmp_path_factory.mktemp("fleet"), "--seed", str(SEED), timeout_s=420.0)
    assert result.returncode == 0, result.output[-3000:] + result.log("sim")[-1500:]
    return result


@pytest.fixture(scope="module")
def mission(run: object) -> MissionData:
    return load_mission(run.bag, progress=False)  # type: ignore[attr-defined]


@pytest.fixture(scope="module")
def report(mission: MissionData) -> MissionReport:
    return build_report(mission, SPRAY_RADIUS_M, RESOLUTION_M).report


def test_every_drone_completes(run: object, mission: MissionData) -> None:
    summary = run.summary()  # type: ignore[attr-defined]
    assert summary["outcome"] == "complete"
    assert summary["phases"] == ["LANDED"] * 5
    assert len(mission.drones) == 5
    for d in mission.drones:
        assert bool(d.landed[-1]), f"drone {d.drone_id} did not end on the ground"
        assert d.spraying.any(), f"drone {d.drone_id} never sprayed"


def test_the_bag_holds_every_step(run: object, mission: MissionData) -> None:
    """The default layout records in the lockstep_fleet process: no state is lost to a lagging
    recorder (a separate one lost 40-56 % at this rate), from state 0 to touchdown."""
    assert "lockstep_fleet" in {p.stem for p in run.logs.glob("*.log")}  # type: ignore[attr-defined]
    for d in mission.drones:
        assert d.step[0] == 0, f"drone {d.drone_id}: the bag starts at step {d.step[0]}"
        missing = np.setdiff1d(np.arange(d.step[-1] + 1), d.step)
        assert missing.size == 0, f"drone {d.drone_id}: {missing.size} steps missing, first {missing[:5]}"


def test_tracking_coverage_and_safety(report: MissionReport) -> None:
    assert report.max_tracking_error_m <= 0.12
    assert report.over_spray_pct <= 0.5
    assert report.under_spray_pct <= 0.5
    assert report.keepout_entries == 0
    assert report.min_separation_m >= 4.0


def test_ros_run_reproduces_the_offline_cores(mission: MissionData) -> None:
    refs = []
    for segs in mission.references:
        assert len(segs) == 1, "one plan per run"
        refs.append((segs[0].trajectory, segs[0].t0_s))
    steps = [d.step for d in mission.drones]
    n_steps = int(min(s.max() for s in steps))
    offline = fleet_run.replay_offline(refs, n_steps, SEED)
    worst = 0.0
    for i, d in enumerate(mission.drones):
        keep = d.step <= n_steps
        worst = max(worst, float(np.abs(d.position_m[keep] - offline[d.step[keep], i]).max()))
    assert worst <= 1e-6, f"ROS run and offline cores differ by {worst:.3e} m"
