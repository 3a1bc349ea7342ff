"""Fault tests of the fleet (fleet.sh, separate processes, lockstep):

- a broken field file: the fleet refuses to take off and says why;
- a controller killed mid-mission: its drone holds at once in sim time (the sim
  drops it from the lockstep after lockstep_drone_timeout_s = 0.5 s wall), the
  others finish, mission_node and the bag record the event;
- the bag's writer SIGKILLed mid-mission (a separate recorder, or the lockstep_fleet
  that hosts it): the repaired bag lost at most ~1 s.

The kill test flies a small field (60 x 30 m, one pass) to stay short.
"""

from __future__ import annotations

import os
import re
import signal
import time
from pathlib import Path

import fleet_run  # tests/conftest.py puts tests/ on sys.path
import pytest
from rclpy.serialization import deserialize_message

from agri_analysis.bag_io import BagReader
from agri_msgs.msg import DroneCommand, FleetState

pytestmark = pytest.mark.graph

VICTIM = 4
CONTROL_RATE_HZ = 100.0
KILL_TEST_MAX_RTF = 4.0



def test_broken_field_file_refuses_take_off(tmp_path: Path) -> None:
    bad = tmp_path / "field.yaml"
    bad.write_text("boundary: [[0, 0], [10, 0]]\nobstacles: []\n")
    run = fleet_run.run_fleet(tmp_path / "run", "--field", str(bad), timeout_s=60.0)
    assert run.returncode == 2
    assert "refusing to take off" in run.output
    assert str(bad) in run.output
    assert not list(run.logs.glob("*.log")), "no node may start with a broken field"
    assert not run.bag.exists()


def _sim_per_wall(mission_log: str) -> float:
    """Sim seconds per wall second between mission_node's first and last progress line in flight."""
    points = [(float(m.group(1)), float(m.group(2))) for m in
              re.finditer(r"^\[INFO\] \[(\d+\.\d+)\] \[mission\]: progress .* sim +(\d+\.\d+) s$",
                          mission_log, re.MULTILINE) if float(m.group(2)) > 0.0]
    assert len(points) >= 3, mission_log[-2000:]
    (w0, s0), (w1, s1) = points[0], points[-1]
    return (s1 - s0) / (w1 - w0)


def _wait_for(predicate: object, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():  # type: ignore[operator]
            return True
        time.sleep(0.2)
    return False


def test_killed_controller_holds_its_drone_and_the_others_finish(tmp_path: Path) -> None:
    field = fleet_run.small_field(tmp_path)
    out = tmp_path / "run"
    proc = fleet_run.start_fleet(out, "--field", str(field), "--solo-controllers", str(VICTIM))
    run = fleet_run.FleetRun(out, 0, "")
    try:
        # mid-mission: the victim's controller is up and the fleet is spraying
        assert _wait_for(lambda: "SPRAYx5" in run.log("mission"), 240.0), run.log("mission")[-2000:]
        os.kill(int((out / "logs" / f"controller_{VICTIM}.pid").read_text()), signal.SIGKILL)
        text, _ = proc.communicate(timeout=240.0)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.communicate(timeout=60.0)
    assert proc.returncode == 1, text  # a node died: non-zero, after the others landed
    assert f"controller_{VICTIM} died" in text
    mission_log = run.log("mission")
    assert f"drone {VICTIM}: controller dead" in mission_log
    summary = run.summary()
    assert summary["outcome"] == "complete_with_losses"
    assert summary["dead_drones"] == [VICTIM]
    assert summary["phases"][:VICTIM] == ["LANDED"] * VICTIM

    last_cmd_step = -1
    first_hold_step: int | None = None
    with BagReader(run.bag) as bag:
        for topic, _, _, data in bag.raw_messages([f"/drone_{VICTIM}/command", "/fleet/state"]):
            if topic == "/fleet/state":
                st = deserialize_message(data, FleetState).drones[VICTIM]
                if st.holding and first_hold_step is None and last_cmd_step >= 0:
                    first_hold_step = int(st.step)
            else:
                cmd = deserialize_message(data, DroneCommand)
                if not cmd.hold:
                    last_cmd_step = max(last_cmd_step, int(cmd.step))
    assert last_cmd_step > 0, "the victim flew before it was killed"
    assert first_hold_step is not None, "the bag records the victim holding"
    assert (first_hold_step - last_cmd_step) / CONTROL_RATE_HZ <= 0.5


@pytest.mark.parametrize(("layout", "victim"), [("composed", "lockstep_fleet")])
def test_sigkilled_recorder_loses_at_most_a_second(tmp_path: Path, layout: str, victim: str) -> None:
    """SIGKILL the process that writes the bag mid-mission (in the default composed layout the
    lockstep_fleet that hosts the recorder): the fleet stops with a non-zero exit, and the repaired
    bag holds everything received up to at most ~1 s (wall) before the kill. Measured 0.050 s; with
    ("split", "recorder") 0.012 s (left out of CI for time: test_recorder_node.py SIGKILLs a
    separate recorder_node)."""
    from mcap.reader import make_reader

    from agri_analysis.bag_repair import find_mcap, repair_bag

    field = fleet_run.small_field(tmp_path)
    out = tmp_path / "run"
    # Paced: unpaced, the small mission (59 s of sim) flew in ~2 s of wall on an idle machine and could
    # end between mission_node's once-a-second progress line and the kill (then nothing is killed mid-run).
    # At 4x its spraying pass lasts ~4 s of wall.
    proc = fleet_run.start_fleet(out, "--field", str(field), "--layout", layout, "--max-rtf", str(KILL_TEST_MAX_RTF))
    run = fleet_run.FleetRun(out, 0, "")
    try:
        assert _wait_for(lambda: "SPRAYx5" in run.log("mission"), 240.0), run.log("mission")[-2000:]
        time.sleep(0.5)
        pid = int((out / "logs" / f"{victim}.pid").read_text())
        kill_ns = time.time_ns()
        os.kill(pid, signal.SIGKILL)
        text, _ = proc.communicate(timeout=120.0)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.communicate(timeout=60.0)
    assert proc.returncode == 1, text
    assert f"{victim} died" in text
    assert _sim_per_wall(run.log("mission")) <= KILL_TEST_MAX_RTF * 1.1, "the pace limit held the lockstep"
    repaired = repair_bag(run.bag, tmp_path / "repaired")
    assert repaired.messages > 0
    with find_mcap(tmp_path / "repaired").open("rb") as fh:
        received = [(m.publish_time, ch.topic) for _s, ch, m in make_reader(fh).iter_messages()]
    last_state_ns = max(t for t, topic in received if topic == "/fleet/state")
    lost_s = (kill_ns - last_state_ns) * 1e-9
    assert 0.0 <= lost_s <= 1.0, f"{lost_s:.2f} s of /fleet/state lost before the SIGKILL"
