"""Conformance of ``mavlink_vehicle`` with the recorded ArduCopter SITL session.

The ground-station side of ``shared/reference/arducopter-guided.tlog`` (every
packet from system 255, raw bytes, at its recorded time) is replayed over
loopback UDP against a :class:`VehicleServer` with the reference boot
timeline, on one fake clock (a co-simulation, as SITL's lock-step: vehicle
clocks, stream rates and GUID_TIMEOUT all run on it; timings are exact to
STEP_S whatever the machine's load). The replies are summarised by the
same functions as the recording and compared:

- COMMAND_ACK (command, result) sequence: identical;
- "Arm: ..." STATUSTEXT lines of every refused arm: identical sets;
- HEARTBEAT (custom_mode, base_mode, system_status) sequence (runs collapsed):
  identical; mode-change HEARTBEATs within MODE_HB_TOL_S of the command;
- streams: which messages arrive in each window (POSITION_TARGET_LOCAL_NED only
  under GUIDED position/velocity control, LOCAL_POSITION_NED only once the EKF
  has a position); rates within RATE_TOL (relative);
- GUID_TIMEOUT: the echoed velocity drops to zero TIMEOUT_TOL_S around the
  recorded +3.05 s, the drone comes to rest (|v| < 0.1 m/s) STOP_TOL_S around
  the recorded +4.7 s, within DRIFT_TOL_M of the recorded 1.5 m drift;
- NAV_LAND to a disarmed HEARTBEAT: within LAND_TOL_S of the recorded 12.9 s.
"""

from __future__ import annotations

import socket
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from agri_sim.disturbance import DisturbanceConfig
from agri_sim.mavlink_vehicle_config import BootTimeline, EndpointConfig
from agri_sim.mavlink_vehicle_server import ServerConfig, VehicleServer

REF = Path(__file__).resolve().parents[4] / "shared" / "reference"
TLOG = REF / "arducopter-guided.tlog"
STEP_S = 0.002
MODE_HB_TOL_S = 0.15
RATE_TOL = 0.06
TIMEOUT_TOL_S = 0.3
DRIFT_TOL_M = 1.0
STOP_TOL_S = 0.6
LAND_TOL_S = 3.0
ACTIVE_TOL_S = 1.6
pytestmark = [pytest.mark.skipif(not TLOG.exists(), reason=f"reference tlog not found at {TLOG}"),
              pytest.mark.slow]


@dataclass(frozen=True)
class Rec:
    """One message: time (s from the start of the session) and the decoded message."""

    t: float
    msg: Any


def _tlog() -> list[Rec]:
    conn = mavutil.mavlink_connection(str(TLOG), dialect="ardupilotmega")
    out: list[Rec] = []
    t0 = None
    while (m := conn.recv_match()) is not None:
        t0 = m._timestamp if t0 is None else t0
        out.append(Rec(m._timestamp - t0, m))
    return out


def _replay(gcs: list[Rec], port: int) -> list[Rec]:
    """Send the GCS packets on their schedule; return the vehicle's replies on the vehicle clock.

    A co-simulation on one fake clock (STEP_S resolution): packets due are sent, the server is
    serviced at that instant, and its replies (delivered into our socket during its ``sendto`` on
    loopback) are read and stamped with the same instant. Independent of the machine's load.
    """
    server = VehicleServer(ServerConfig(
        endpoints=(EndpointConfig(url=f"udpin:127.0.0.1:{port}", boot=BootTimeline()),),
        homes_enu_m=((0.0, 0.0, 0.0),), disturbance=DisturbanceConfig.calm()))
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setblocking(False)
    parser = mavlink2.MAVLink(None)
    parser.robust_parsing = True
    replies: list[Rec] = []
    server.start(0.0)
    try:
        end = gcs[-1].t + 0.5
        k = 0
        now = 0.0
        while now < end:
            now += STEP_S
            while k < len(gcs) and gcs[k].t <= now:
                sock.sendto(bytes(gcs[k].msg.get_msgbuf()), ("127.0.0.1", port))
                k += 1
            server.service(now)
            while True:
                try:
                    data = sock.recv(65535)
                except BlockingIOError:
                    break
                for m in parser.parse_buffer(data) or []:
                    replies.append(Rec(now, m))
    finally:
        server.close()
        sock.close()
    return replies


@pytest.fixture(scope="module")
def sessions() -> dict[str, list[Rec]]:
    log = _tlog()
    gcs = [r for r in log if r.msg.get_srcSystem() == 255]
    vehicle = [r for r in log if r.msg.get_srcSystem() == 1]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = int(s.getsockname()[1])
    return {"gcs": gcs, "tlog": vehicle, "ours": _replay(gcs, port)}


def _of(recs: list[Rec], kind: str) -> list[Rec]:
    return [r for r in recs if r.msg.get_type() == kind]


def acks(recs: list[Rec]) -> list[tuple[int, int]]:
    return [(int(r.msg.command), int(r.msg.result)) for r in _of(recs, "COMMAND_ACK")]


def arm_lines(recs: list[Rec], gcs: list[Rec]) -> list[frozenset[str]]:
    """For every ARM command: the set of "Arm: ..." lines within 0.5 s after it."""
    arms = [r.t for r in _of(gcs, "COMMAND_LONG") if int(r.msg.command) == 400]
    texts = [(r.t, r.msg.text) for r in _of(recs, "STATUSTEXT") if r.msg.text.startswith("Arm")]
    return [frozenset(x for t, x in texts if a - 0.05 <= t <= a + 0.5) for a in arms]


def heartbeat_runs(recs: list[Rec]) -> list[tuple[int, int, int]]:
    out: list[tuple[int, int, int]] = []
    for r in _of(recs, "HEARTBEAT"):
        key = (int(r.msg.custom_mode), int(r.msg.base_mode), int(r.msg.system_status))
        if not out or out[-1] != key:
            out.append(key)
    return out


def types_between(recs: list[Rec], t0: float, t1: float) -> set[str]:
    return {r.msg.get_type() for r in recs if t0 <= r.t < t1}


def rate_hz(recs: list[Rec], kind: str, t0: float, t1: float) -> float:
    return sum(1 for r in _of(recs, kind) if t0 <= r.t < t1) / (t1 - t0)


def test_command_acks_match(sessions: dict[str, list[Rec]]) -> None:
    ours, ref = acks(sessions["ours"]), acks(sessions["tlog"])
    assert ours == ref
    assert ref.count((400, 4)) == 20  # one arm refused at boot + 19 while the EKF initialises


def test_refused_arm_lines_match(sessions: dict[str, list[Rec]]) -> None:
    assert arm_lines(sessions["ours"], sessions["gcs"]) == arm_lines(sessions["tlog"], sessions["gcs"])


def test_heartbeat_modes_and_bits_match(sessions: dict[str, list[Rec]]) -> None:
    assert heartbeat_runs(sessions["ours"]) == heartbeat_runs(sessions["tlog"])


def test_mode_changes_answer_with_an_immediate_heartbeat(sessions: dict[str, list[Rec]]) -> None:
    ours = _of(sessions["ours"], "HEARTBEAT")
    for r in _of(sessions["gcs"], "SET_MODE"):
        want = int(r.msg.custom_mode)
        first = next(h for h in ours if h.t >= r.t - 0.01 and int(h.msg.custom_mode) == want)
        assert first.t - r.t < MODE_HB_TOL_S
    land = next(r.t for r in _of(sessions["gcs"], "COMMAND_LONG") if int(r.msg.command) == 21)
    first_land = next(h for h in ours if int(h.msg.custom_mode) == 9)
    assert 0.0 <= first_land.t - land < MODE_HB_TOL_S


def test_streams_per_window(sessions: dict[str, list[Rec]]) -> None:
    windows = {
        "boot before ready": (1.0, 2.2),
        "guided, no position yet": (3.5, 40.0),
        "position target": (51.0, 59.5),
        "velocity target": (61.0, 64.5),
        "attitude control": (71.6, 73.9),
        "land": (82.0, 96.0),
    }
    for name, (t0, t1) in windows.items():
        ours = types_between(sessions["ours"], t0, t1) - {"STATUSTEXT", "PARAM_VALUE", "TIMESYNC", "COMMAND_ACK"}
        ref = types_between(sessions["tlog"], t0, t1) - {"STATUSTEXT", "PARAM_VALUE", "TIMESYNC", "COMMAND_ACK"}
        assert ours == ref, name


def test_stream_rates_match(sessions: dict[str, list[Rec]]) -> None:
    for kind in ("ATTITUDE", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "SYS_STATUS", "BATTERY_STATUS"):
        ours = rate_hz(sessions["ours"], kind, 45.0, 70.0)
        ref = rate_hz(sessions["tlog"], kind, 45.0, 70.0)
        assert abs(ours - ref) <= RATE_TOL * ref, kind
    ours_pt = rate_hz(sessions["ours"], "POSITION_TARGET_LOCAL_NED", 51.0, 70.0)
    assert abs(ours_pt - 10.0) <= RATE_TOL * 10.0


def test_first_local_position_waits_for_the_ekf(sessions: dict[str, list[Rec]]) -> None:
    ours = _of(sessions["ours"], "LOCAL_POSITION_NED")[0].t
    ref = _of(sessions["tlog"], "LOCAL_POSITION_NED")[0].t
    assert abs(ours - ref) < 0.3


def test_guid_timeout_brakes_to_a_hold(sessions: dict[str, list[Rec]]) -> None:
    last_vel = max(r.t for r in _of(sessions["gcs"], "SET_POSITION_TARGET_LOCAL_NED") if r.msg.type_mask == 3527)

    def zero_echo(recs: list[Rec]) -> float:
        echoes = [r for r in _of(recs, "POSITION_TARGET_LOCAL_NED") if r.t > last_vel]
        return next(r.t for r in echoes if abs(r.msg.vx) < 1e-6) - last_vel

    def drift(recs: list[Rec]) -> float:
        pos = [(r.t, r.msg.x) for r in _of(recs, "LOCAL_POSITION_NED")]
        x_at = np.interp([last_vel + 3.0, 70.5], [p[0] for p in pos], [p[1] for p in pos])
        return float(x_at[1] - x_at[0])

    assert abs(zero_echo(sessions["ours"]) - zero_echo(sessions["tlog"])) < TIMEOUT_TOL_S
    assert abs(drift(sessions["ours"]) - drift(sessions["tlog"])) < DRIFT_TOL_M
    hb = [r for r in _of(sessions["ours"], "HEARTBEAT") if last_vel < r.t < 70.0]
    assert all(int(h.msg.custom_mode) == 4 for h in hb)  # stays in GUIDED

    def at_rest(recs: list[Rec]) -> float:
        """Time after the last setpoint from which |vx| < 0.1 m/s until the attitude leg (71 s)."""
        vx = [(r.t, abs(r.msg.vx)) for r in _of(recs, "LOCAL_POSITION_NED") if last_vel + 3.0 < r.t < 71.0]
        moving = [t for t, v in vx if v >= 0.1]
        return (max(moving) if moving else last_vel + 3.0) - last_vel

    assert abs(at_rest(sessions["ours"]) - at_rest(sessions["tlog"])) < STOP_TOL_S


def test_position_leg_and_guid_timeout_parameter(sessions: dict[str, list[Rec]]) -> None:
    end = [r.msg for r in _of(sessions["ours"], "LOCAL_POSITION_NED") if 59.0 < r.t < 60.0]
    assert abs(end[-1].x - 20.0) < 0.3
    assert abs(end[-1].z + 5.0) < 0.3
    pv = [r.msg for r in _of(sessions["ours"], "PARAM_VALUE") if r.msg.param_id == "GUID_TIMEOUT"]
    assert len(pv) == 1
    assert (pv[0].param_value, pv[0].param_type, pv[0].param_index) == (3.0, 9, 65535)


def test_refused_commands(sessions: dict[str, list[Rec]]) -> None:
    texts = [r.msg.text for r in _of(sessions["ours"], "STATUSTEXT") if 78.9 < r.t < 80.9]
    assert texts == ["No such mode 231"]
    for r in _of(sessions["ours"], "COMMAND_ACK"):
        assert (r.msg.target_system, r.msg.target_component, r.msg.progress, r.msg.result_param2) == (255, 190, 0, 0)


def test_takeoff_and_landing_timings(sessions: dict[str, list[Rec]]) -> None:
    def active_after_takeoff(recs: list[Rec]) -> float:
        return next(r.t for r in _of(recs, "HEARTBEAT") if int(r.msg.system_status) == 4)

    def land_to_disarmed(recs: list[Rec], land_t: float) -> float:
        return next(r.t for r in _of(recs, "HEARTBEAT") if r.t > land_t and not r.msg.base_mode & 0x80) - land_t

    land = next(r.t for r in _of(sessions["gcs"], "COMMAND_LONG") if int(r.msg.command) == 21)
    assert abs(active_after_takeoff(sessions["ours"]) - active_after_takeoff(sessions["tlog"])) < ACTIVE_TOL_S
    assert abs(land_to_disarmed(sessions["ours"], land) - land_to_disarmed(sessions["tlog"], land)) < LAND_TOL_S
    counts: dict[str, int] = defaultdict(int)
    for r in _of(sessions["ours"], "STATUSTEXT"):
        counts[r.msg.text.split(" at ")[0]] += 1
    assert counts["Arming motors"] == 1
    assert counts["Disarming motors"] == 1
    assert counts["SIM Hit ground"] == 1

