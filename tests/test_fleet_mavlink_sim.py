"""The ``mavlink-sim`` backend end to end (fleet.sh, separate processes, real time):

planner -> formation -> 3 controller_nodes -> 3 bridge_nodes -> MAVLink 2 over UDP ->
mavlink_vehicle (3 simulated ArduCopters) -> recorder -> report. Each bridge's auto
start switches to GUIDED, arms, lets the autopilot take off, streams the reference, and
lands. Asserted from the bag and the run's summary:

- every drone completes and lands; mission time counts from the first status (wall clock),
  not the wall epoch;
- one reference clock: each bridge hovers at its take-off height until mission_node's
  start barrier gives the fleet one start, announces it as ``reference_start``, and its
  controller reports 0 % and keeps the valve shut before that, so the spray follows the
  flight (the coverage from the bag) instead of running ahead by the take-off, and the
  drones fly the plan on one clock: its 4 m separation holds in the air (without the
  barrier each drone started after its own take-off, up to 3 s apart, and two came 1.7 m
  close on the transit);
- the report reads the flight against the announced clock (and the fleet's hold history):
  RMS tracking error <= 0.3 m, max <= 2 m. This is a real-time loop of 11 processes on 2 cores; the bridges stamp each
  state with when the vehicle measured it (TIMESYNC offset): 0.29-0.40 m max, 0.05-0.08 m
  RMS in four runs at load 2-5. A stalled vehicle process slips its clock (as SITL does):
  one fresh-clone CI run read 1.39 m max / 0.44 m RMS, every drone "ahead" by the 0.34 s
  slip, because the offset estimate kept the pre-slip reply for its 16 s window (now a
  jump resets it), and a real stall leaves the drones physically behind for a moment, so
  the max gets room. The MAVLink tracking itself is measured on a fake clock (agri_sim
  tests/test_mavlink_mission_cosim.py, <= 0.1 m). Against the first command's clock a bag read 83 m.

Fleet hold: drone 1's radio drops both ways for 3 s on the pass (``--link-outage``, 21 s after its
first setpoint: ~5 s into the pass). Asserted: mission_node holds the fleet; drone 1 stopped behind its
reference (GUID_TIMEOUT 0.5 s, then back to its last target), so the fleet rewinds along its paths to
it, and resumes; between the rewind and the resume every drone's progress stands still and the
healthy drones hover; the fleet keeps its 4 m separation (the lanes are 6 m apart); nothing is left
unsprayed (each drone's valve stays shut over what it sprayed, and opens where it stopped); the
over-spray grows by at most one spray disc per drone: the coverage model counts a valve that shut at
a stop and opened there again as two passes overlapping by about a disc. The healthy drones'
tracking stays within the bounds above (drone 1's is not bounded during the outage: its position is
unknown and its autopilot holds on its own). On the transit the paths of neighbours are only 2.9 m
apart (4 m at equal time): a drone that stops there comes too close whatever the rejoin (docs/STATUS.md).

A one-pass field (60 x 18 m, 3 drones) keeps it near 90 s of wall time.
"""

from __future__ import annotations

from pathlib import Path

import fleet_run  # tests/conftest.py puts tests/ on sys.path
import numpy as np
import pytest

from agri_analysis.bag_io import BagReader
from agri_analysis.mission_data import load_mission
from agri_analysis.report import build_report
from agri_common.fleet_clock import rewind_duration_s
from agri_common.msg_convert import time_to_ns

pytestmark = pytest.mark.graph

N_DRONES = 3
FAULTY = 1
FIELD = """\
name: one-pass-mavlink-field
keepout_margin_m: 1.0
boundary: [[0, 0], [60, 0], [60, 18], [0, 18]]
obstacles: []
"""


def test_mavlink_sim_fleet_flies_the_mission_on_one_reference_clock(tmp_path: Path) -> None:
    field = tmp_path / "field.yaml"
    field.write_text(FIELD, encoding="utf-8")
    run = fleet_run.run_fleet(tmp_path / "run", "--backend", "mavlink-sim", "--drones", str(N_DRONES),
                              "--field", str(field), "--link-outage", f"{FAULTY}:21:3", timeout_s=400.0)
    assert run.returncode == 0, run.output[-3000:]
    summary = run.summary()
    assert summary["outcome"] == "complete", summary
    assert summary["phases"] == ["LANDED"] * N_DRONES
    assert summary["clock"] == "wall"
    assert 30.0 < summary["sim_time_s"] < 300.0  # mission time, not seconds since 1970
    assert summary["fleet_holds"] >= 1, summary  # a stalled vehicle process on a loaded machine may add one
    assert 3.0 < summary["fleet_hold_lost_s"] < 40.0, summary
    for i in range(N_DRONES):  # as real aircraft: each in its own EKF frame, each holding its own fence
        log = run.log(f"bridge_{i}")
        assert "vehicle EKF origin set" in log, log[-2000:]
        assert "fence uploaded" in log, log[-2000:]

    starts: dict[int, list[float]] = {}
    statuses: dict[int, list[tuple[float, float]]] = {}
    with BagReader(run.bag) as bag:
        topics = bag.topics()
        wanted = [t for t in topics if t.endswith(("/reference_start", "/mission_status", "/fleet/hold"))]
        holds = []
        for topic, _log_ns, msg in bag.messages(wanted):
            if topic == "/fleet/hold":
                holds.append(msg)
                continue
            i = int(topic.split("/")[1].removeprefix("drone_"))
            if topic.endswith("/reference_start"):
                starts.setdefault(i, []).append(time_to_ns(msg) * 1e-9)
            else:
                statuses.setdefault(i, []).append((time_to_ns(msg.header.stamp) * 1e-9, float(msg.progress_pct)))
    assert sorted(starts) == list(range(N_DRONES)), f"every bridge announced its start: {starts}"
    # one clock for the fleet (mission_node's start barrier): the formation's separation holds in the air
    t0s = [starts[i][0] for i in range(N_DRONES)]
    assert max(t0s) - min(t0s) <= 0.1, f"reference starts spread over {max(t0s) - min(t0s):.2f} s"
    for i in range(N_DRONES):
        (t0,) = starts[i]  # once: one reference, one take-off
        before = [pct for t, pct in statuses[i] if t < t0 - 0.05]
        assert before, f"drone {i}: statuses before its take-off was done"
        assert max(before) == 0.0, f"drone {i}: progress ran ahead of the flight"
        assert max(pct for _t, pct in statuses[i]) == pytest.approx(100.0)

    # drone 1's outage holds the fleet; drone 1 stopped behind its reference, so the fleet rewinds to it
    # along the paths; then it resumes. Between the end of the rewind and the resume every drone's
    # progress stands still.
    assert holds, "no /fleet/hold recorded"
    assert f"drone {FAULTY}" in holds[0].reason, holds[0].reason
    last = holds[-1]
    instants = [time_to_ns(t) * 1e-9 for t in last.instants]
    t_hold = instants[0]
    first_resume = list(last.holds).index(False)
    t_resume = instants[first_resume]
    rewinds = [(t, r) for t, r in zip(instants[:first_resume], last.rewinds_s, strict=False) if r > 0.0]
    assert rewinds, f"the fleet did not rewind to drone {FAULTY}: {list(last.rewinds_s)}"
    t_rewind, rewind_s = rewinds[0]
    assert 0.2 < rewind_s < 10.0
    at_rest = t_rewind + rewind_duration_s(rewind_s, float(last.ramp_s)) + 0.3  # rewound and stopped
    assert at_rest + 1.0 < t_resume < t_hold + 40.0
    for i in range(N_DRONES):
        stopped = [pct for t, pct in statuses[i] if at_rest <= t <= t_resume]
        assert stopped, f"drone {i}: no status while the fleet held"
        assert max(stopped) - min(stopped) < 0.05, f"drone {i}: progress ran on in the hold"
        assert max(pct for t, pct in statuses[i] if t > t_resume + 5.0) > max(stopped) + 1.0

    mission = load_mission(run.bag, progress=False)
    for i, segs in enumerate(mission.references):
        assert [s.t0_s for s in segs] == pytest.approx(starts[i])
    data = build_report(mission)
    rep = data.report
    for d in mission.drones:  # the healthy drones hovered while held
        if d.drone_id == FAULTY:
            continue
        sel = (d.t_s >= at_rest) & (d.t_s <= t_resume)
        step = np.linalg.norm(np.diff(d.position_m[sel, :2], axis=0), axis=1)
        assert float(step.sum()) < 1.0, f"drone {d.drone_id} moved {step.sum():.2f} m while the fleet held"
    # spray follows the flight: the one pass is sprayed end to end (planned: ~0 % missed)
    assert rep.under_spray_pct <= 1.0, rep
    # ... and once: every drone's valve shut at the hold and reopened where it had shut, which the
    # coverage model takes as one pass continued (it counted a disc-sized lens per drone before)
    assert rep.over_spray_pct <= 1.0, rep
    healthy = [r for r in rep.drones if r.drone_id != FAULTY]
    assert all(r.rms_tracking_error_m <= 0.3 for r in healthy), rep
    assert all(r.max_tracking_error_m <= 2.0 for r in healthy), rep
    assert rep.keepout_entries == 0
    assert rep.min_separation_m >= 4.0
    sprayed = [d.spraying for d in mission.drones]
    assert all(np.any(s) for s in sprayed)
