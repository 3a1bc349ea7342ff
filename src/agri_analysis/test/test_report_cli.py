"""``./agri report`` on synthetic bags: the reference clock convention (t = 0 at the
first answered state), resent lockstep states counted once, /fleet/state as the
only state source, the files written, and every bad input exiting 2 writing nothing."""

from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import box

from agri_analysis.mission_data import load_mission
from agri_analysis.report_cli import main as report_main
from agri_common.field import Field, Obstacle
from agri_common.msg_convert import field_to_msg, trajectory_to_msg
from agri_common.trajectory import Trajectory
from agri_common.types import Phase
from agri_msgs.msg import DroneCommand, FleetState, PlanInfo

_spec = importlib.util.spec_from_file_location("bagmaker", Path(__file__).with_name("bagmaker.py"))
assert _spec is not None
assert _spec.loader is not None
bagmaker = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bagmaker)

MS = 1_000_000
FIELD = Field(box(0, 0, 40, 20), (Obstacle("pole", (30.0, 15.0), 1.0),), keepout_margin_m=1.0)


def _reference(n: int = 200) -> Trajectory:
    t = 0.1 * np.arange(n)
    pos = np.stack([5 + 0.15 * t * 10 / 1.5, np.full(n, 5.0), np.full(n, 5.0)], axis=1)
    phase = np.full(n, int(Phase.SPRAY), np.uint8)
    phase[:10] = Phase.TAKEOFF
    z = np.zeros((n, 3))
    return Trajectory(t, pos, z, z, np.zeros(n), np.zeros(n), phase == Phase.SPRAY, phase, 0, 7)


def _items(offset_m: float, fleet: bool, reference_log_ns: int = 10 * MS) -> list[tuple[str, object, int]]:
    """Step 0 is resent 3 times before the reference arrives; the first command answers step 0
    at sim time 0.5 s; the drone then tracks the reference with a lateral ``offset_m``."""
    ref = _reference()
    items: list[tuple[str, object, int]] = [("/fleet/field", field_to_msg(FIELD), 0)]
    plan = PlanInfo(plan_id=7, method="apf", planning_time_s=1.25, duration_s=ref.duration_s, reached=True)
    items.append(("/fleet/plan_info", plan, 0))
    t_first = 0.5
    for k in range(3):  # resends of the first state while nothing answers
        items.append(("/drone_0/state", bagmaker.state_msg(0, 0, t_first, ref.position_m[0]), k * MS))
    items.append(("/drone_0/reference", trajectory_to_msg(ref), reference_log_ns))
    for k in range(ref.n):
        t = t_first + ref.t_s[k]
        p = ref.position_m[k] + np.array([0.0, offset_m if ref.phase[k] == Phase.SPRAY else 3.0, 0.0])
        st = bagmaker.state_msg(0, k, t, p, spraying=bool(ref.spray[k]))
        log = round(t * 1e9) + 20 * MS
        if fleet:
            items.append(("/fleet/state", FleetState(step=k, drones=[st]), log))
        else:
            items.append(("/drone_0/state", st, log))
        items.append(("/drone_0/command", DroneCommand(drone_id=0, step=k), log + MS))
    return sorted(items, key=lambda it: it[2])


@pytest.mark.parametrize("fleet", [False, True])
def test_report_from_a_bag(tmp_path: Path, fleet: bool) -> None:
    bag = bagmaker.write_bag(tmp_path / "bag", _items(0.25, fleet))
    mission = load_mission(bag, progress=False)
    (series,) = mission.drones
    assert series.n == 200  # the resends count once
    assert mission.references[0][0].t0_s == pytest.approx(0.5)
    out = tmp_path / "report"
    assert report_main([str(bag), "--out", str(out), "--no-progress"]) == 0
    data = json.loads((out / "report.json").read_text())
    assert data["max_tracking_error_m"] == pytest.approx(0.25)  # the take-off offset of 3 m is excluded
    assert data["planning_time_s"] == pytest.approx(1.25)
    assert data["keepout_entries"] == 0
    assert data["drones"][0]["tracked_samples"] == 190
    for name in ("report.md", "paths.png", "coverage.png", "tracking_error.png"):
        assert (out / name).stat().st_size > 0
    assert "over-spray" in (out / "report.md").read_text()


def test_a_reference_recorded_late_still_starts_at_the_first_command(tmp_path: Path) -> None:
    """The recorder got the latched reference 1.2 s after the controller began answering
    with it: the reference still starts at the state of the first command (0.5 s)."""
    bag = bagmaker.write_bag(tmp_path / "bag", _items(0.25, True, reference_log_ns=1_700 * MS))
    mission = load_mission(bag, progress=False)
    assert mission.references[0][0].t0_s == pytest.approx(0.5)
    out = tmp_path / "report"
    assert report_main([str(bag), "--out", str(out), "--no-progress"]) == 0
    assert json.loads((out / "report.json").read_text())["max_tracking_error_m"] == pytest.approx(0.25)


def test_a_vehicle_announced_start_is_the_reference_clock(tmp_path: Path) -> None:
    """MAVLink backends: the bridge's /drone_<i>/reference_start (t = 0 after the autopilot's own
    take-off) wins over the first command; the drone here started the reference 2.0 s late."""
    from builtin_interfaces.msg import Time

    late_s = 2.0
    items = []
    for topic, msg, log_ns in _items(0.25, False):
        log = log_ns
        if topic in ("/drone_0/state", "/drone_0/command") and log > 15 * MS:
            t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 if topic == "/drone_0/state" else 0.0
            if topic == "/drone_0/state":
                t += late_s
                msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), round((t % 1.0) * 1e9)
            log += round(late_s * 1e9)
        items.append((topic, msg, log))
    items.append(("/drone_0/reference_start", Time(sec=2, nanosec=500_000_000), 2_400 * MS))
    bag = bagmaker.write_bag(tmp_path / "bag", sorted(items, key=lambda it: it[2]))
    mission = load_mission(bag, progress=False)
    assert mission.references[0][0].t0_s == pytest.approx(0.5 + late_s)
    out = tmp_path / "report"
    assert report_main([str(bag), "--out", str(out), "--no-progress"]) == 0
    assert json.loads((out / "report.json").read_text())["max_tracking_error_m"] == pytest.approx(0.25)


def test_a_drone_without_a_reference_is_noted_not_hidden(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Drone 1 has states but no reference (a crossed run, a killed formation): the report says so."""
    items = _items(0.25, False)
    items += [("/drone_1/state", bagmaker.state_msg(1, k, 0.5 + 0.1 * k, (10.0, 15.0, 5.0)), 30 * MS + k * MS)
              for k in range(20)]
    bag = bagmaker.write_bag(tmp_path / "bag", sorted(items, key=lambda it: it[2]))
    out = tmp_path / "report"
    assert report_main([str(bag), "--out", str(out), "--no-progress"]) == 0
    data = json.loads((out / "report.json").read_text())
    assert data["max_tracking_error_m"] == pytest.approx(0.25)  # drone 0's: drone 1 has none
    assert data["drones"][1]["max_tracking_error_m"] is None
    assert len(data["notes"]) == 1
    assert "drone 1" in data["notes"][0]
    assert "no reference" in data["notes"][0]
    assert "## Notes" in (out / "report.md").read_text()
    assert "drone 1" in capsys.readouterr().err


def _expect_exit_2(tmp_path: Path, bag: Path, out: Path, capsys: pytest.CaptureFixture[str], what: str) -> None:
    before = sorted(p.name for p in tmp_path.rglob("*"))
    assert report_main([str(bag), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert what in err[0]
    assert sorted(p.name for p in tmp_path.rglob("*")) == before  # nothing written


def test_not_a_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "notabag").mkdir()
    _expect_exit_2(tmp_path, tmp_path / "notabag", tmp_path / "out", capsys, "not a rosbag2 bag")


def test_truncated_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = bagmaker.write_bag(tmp_path / "bag", _items(0.1, False))
    mcap = next(bag.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    _expect_exit_2(tmp_path, bag, tmp_path / "out", capsys, "repair")


def test_bag_without_the_field(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    items = [it for it in _items(0.1, False) if it[0] != "/fleet/field"]
    bag = bagmaker.write_bag(tmp_path / "bag", items)
    _expect_exit_2(tmp_path, bag, tmp_path / "out", capsys, "/fleet/field")


def test_bag_without_states(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    items = [it for it in _items(0.1, False) if not it[0].endswith("/state")]
    bag = bagmaker.write_bag(tmp_path / "bag", items)
    _expect_exit_2(tmp_path, bag, tmp_path / "out", capsys, "state")


def test_unwritable_report_dir(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = bagmaker.write_bag(tmp_path / "bag", _items(0.1, False))
    blocker = tmp_path / "file"
    blocker.write_text("x")
    _expect_exit_2(tmp_path, bag, blocker / "report", capsys, "not a directory")


def test_the_bag_is_never_modified(tmp_path: Path) -> None:
    bag = bagmaker.write_bag(tmp_path / "bag", _items(0.1, False))
    copy = tmp_path / "copy"
    shutil.copytree(bag, copy)
    assert report_main([str(bag), "--out", str(tmp_path / "r"), "--no-progress"]) == 0
    for f in copy.iterdir():
        assert (bag / f.name).read_bytes() == f.read_bytes()
    assert sorted(p.name for p in bag.iterdir()) == sorted(p.name for p in copy.iterdir())


def test_a_plot_that_cannot_be_saved_leaves_no_report_behind(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """report.json and report.md are written with the plots or not at all (a disk that fills while the
    third plot is saved)."""
    from agri_analysis import plots

    bag = bagmaker.write_bag(tmp_path / "bag", _items(0.1, False))
    real = plots.plot_tracking_error

    def full_disk(*args: object, **kwargs: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(plots, "plot_tracking_error", full_disk)
    _expect_exit_2(tmp_path, bag, tmp_path / "out", capsys, "No space left on device")
    monkeypatch.setattr(plots, "plot_tracking_error", real)
    assert report_main([str(bag), "--out", str(tmp_path / "out"), "--no-progress"]) == 0
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "coverage.png", "paths.png", "report.json", "report.md", "tracking_error.png"]
