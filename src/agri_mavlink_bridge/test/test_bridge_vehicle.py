"""The bridge core against the simulated ArduCopter endpoint, in one process over loopback UDP.

The vehicle server runs in a background thread (it is ROS-free); the bridge is
pumped by the test (poll + tick at its setpoint rate). A UDP relay between them
(:class:`UdpRelay`) drops every packet for 2 s to cut the link.
"""

from __future__ import annotations

import logging
import math
import socket
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from agri_common.types import ControlCommand
from agri_mavlink_bridge.bridge import Bridge
from agri_mavlink_bridge.config import BridgeConfig
from agri_mavlink_bridge.frames import euler_ned_to_enu, quaternion_wxyz_to_euler
from agri_mavlink_bridge.relay import UdpRelay
from agri_mavlink_bridge.setpoints import AttitudeTarget, CommandLong, PositionTarget, Setpoint
from agri_mavlink_bridge.signing import SigningKey, load_key
from agri_sim.disturbance import DisturbanceConfig
from agri_sim.mavlink_vehicle_config import BootTimeline, CopterParams, EndpointConfig
from agri_sim.mavlink_vehicle_server import ServerConfig, VehicleServer

pytestmark = pytest.mark.realtime  # wall-clock timing: ./agri test runs it alone, not beside other tests


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Served:
    """A VehicleServer serviced by a thread until stopped; ``samples`` records (t, spray_on)."""

    def __init__(self, server: VehicleServer) -> None:
        self.server = server
        self.samples: list[tuple[float, bool]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            wait = self.server.service()
            self.samples.append((time.monotonic(), self.server.autopilots[0].spray_on))
            time.sleep(min(wait, 0.002))

    def __enter__(self) -> Served:
        self.server.start()
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.server.close()


def make_server(port: int, key: SigningKey | None = None, guid_options: int = 0) -> VehicleServer:
    ep = EndpointConfig(url=f"udpin:127.0.0.1:{port}", boot=BootTimeline.quick(),
                        params=CopterParams(GUID_OPTIONS=float(guid_options)))
    return VehicleServer(ServerConfig(endpoints=(ep,), homes_enu_m=((0.0, 0.0, 0.0),),
                                      disturbance=DisturbanceConfig.calm()), key)


def pump(bridge: Bridge, seconds: float, each: Callable[[], None] | None = None) -> None:
    """Run the bridge loop (poll every 2 ms, tick at the setpoint rate) for ``seconds``."""
    end = time.monotonic() + seconds
    next_tick = time.monotonic()
    while time.monotonic() < end:
        bridge.poll()
        if time.monotonic() >= next_tick:
            if each is not None:
                each()
            bridge.tick()
            next_tick += bridge.config.setpoint_period_s
        time.sleep(0.002)


def wait_for(bridge: Bridge, cond: Callable[[], bool], timeout_s: float) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        pump(bridge, 0.05)
        if cond():
            return True
    return False


def hover_command(seq: int, spray: bool = True) -> ControlCommand:
    """Level hover at 40 kg; the sequence number rides in the yaw set-point (1e-4 rad per step)."""
    z = np.zeros(3)
    return ControlCommand(thrust_world_n=z, collective_thrust_n=40.0 * 9.80665, moment_body_nm=z,
                          attitude_setpoint_rad=np.array([0.0, 0.0, math.pi / 2 + 1e-4 * seq]), spray=spray)


@pytest.fixture
def vehicle_port() -> int:
    return free_udp_port()


def _bridge(port: int, **kw: object) -> Bridge:
    return Bridge(BridgeConfig(connection_url=f"udpout:127.0.0.1:{port}", ack_timeout_s=1.0, **kw))  # type: ignore[arg-type]


def _arm_and_take_off(b: Bridge, altitude_m: float = 3.0) -> None:
    # generous waits: the vehicle runs on the wall clock and slips when the machine is loaded
    assert wait_for(b, lambda: b.link_ok, 10.0)
    assert b.set_mode("GUIDED").success
    assert wait_for(b, lambda: b.arm().success, 15.0)
    assert b.takeoff(altitude_m).success
    assert wait_for(b, lambda: b.snapshot().position_m[2] > altitude_m - 0.3, 40.0)


def test_arming_sequence_and_refused_mode_change(vehicle_port: int) -> None:
    with Served(make_server(vehicle_port)):
        b = _bridge(vehicle_port)
        assert wait_for(b, lambda: b.link_ok and b.snapshot().mode == "STABILIZE", 3.0)
        early = b.arm()  # quick boot: position estimate at 2 s
        assert not early.success
        assert "FAILED" in early.message
        assert b.counters.nacks == 1
        assert b.set_mode("GUIDED").success
        assert wait_for(b, lambda: b.snapshot().mode == "GUIDED", 2.0)
        assert wait_for(b, lambda: b.arm().success, 4.0)
        assert wait_for(b, lambda: b.snapshot().armed, 2.0)
        refused = b.command(CommandLong(176, (1.0, 999.0, 0, 0, 0, 0, 0)), "set_mode 999")
        assert not refused.success
        assert "FAILED" in refused.message
        pump(b, 1.2)
        assert b.snapshot().mode == "GUIDED"
        assert not b.set_mode("WARP").success  # unknown name: refused locally, nothing sent
        assert b.disarm().success
        b.close()


def test_two_second_link_drop_holds_sprays_off_and_sends_nothing_stale(vehicle_port: int) -> None:
    # GUID_OPTIONS bit 3: ArduCopter takes the attitude targets' thrust as a thrust (the bridge checks it)
    with Served(make_server(vehicle_port, guid_options=8)) as served, UdpRelay(vehicle_port) as proxy:
        b = Bridge(BridgeConfig(connection_url=f"udpout:127.0.0.1:{proxy.port}", setpoint_mode="attitude",  # type: ignore[arg-type]
                                hover_thrust=0.5))
        _arm_and_take_off(b)
        seq = [0]
        sent: list[tuple[float, Setpoint, bool]] = []
        b.on_setpoint = lambda sp: sent.append((time.monotonic(), sp, b.link_ok))

        def command() -> None:
            seq[0] += 1
            b.on_command(hover_command(seq[0]))

        pump(b, 1.0, command)
        assert b.spraying
        assert served.server.autopilots[0].spray_on
        t_cut = time.monotonic()
        proxy.set_cut(True)
        lost: list[float] = []
        pump(b, 2.0, lambda: (command(), lost.append(time.monotonic()) if not b.link_ok else None))
        assert lost, "the bridge never noticed the cut"
        assert not b.spraying  # spray taken as off while the link is down
        assert not b.state().spraying
        seq_at_restore = seq[0]
        proxy.set_cut(False)
        t_restore = time.monotonic()
        pump(b, 1.5, command)
        assert b.link_ok
        # a hold was sent once the link was back (at the position where the hold began), before any attitude target
        after = [(t, sp) for t, sp, ok in sent if t > t_restore and ok]
        assert isinstance(after[0][1], PositionTarget)
        assert after[0][1].is_hold
        # no stale setpoint: every attitude target after the restore comes from a command sent after it
        for _, sp in after:
            if isinstance(sp, AttitudeTarget):
                yaw_enu = euler_ned_to_enu(quaternion_wxyz_to_euler(sp.q_wxyz))[2]
                assert round((yaw_enu - math.pi / 2) / 1e-4) > seq_at_restore
        # the vehicle's valve was closed after the link came back (spray off re-sent), then reopened
        closed = [t for t, on in served.samples if t > t_restore and not on]
        assert closed
        assert served.samples[-1][1]
        assert b.failsafe.link_losses >= 1
        assert t_cut < lost[0] < t_cut + 2.0
        b.close()


def test_unsigned_commands_are_refused_by_a_signed_endpoint(vehicle_port: int, tmp_path: Path) -> None:
    key_path = tmp_path / "fleet.key"
    key_path.write_bytes(bytes(range(32)))
    key = load_key(key_path)
    with Served(make_server(vehicle_port, key)) as served:
        unsigned = _bridge(vehicle_port)
        assert wait_for(unsigned, lambda: unsigned.link_ok, 3.0)  # signed telemetry still parses
        result = unsigned.set_mode("GUIDED")
        assert not result.success
        assert "no COMMAND_ACK" in result.message
        assert served.server.counters[0].bad_signature > 0
        assert served.server.autopilots[0].mode != 4
        unsigned.close()
        signed = Bridge(BridgeConfig(connection_url=f"udpout:127.0.0.1:{vehicle_port}", key_file=str(key_path)), key)
        assert wait_for(signed, lambda: signed.link_ok, 3.0)
        # MAVLink 2 from the first packet: a v1 -> v2 switch would have replaced the unsigned-by-then mav object
        assert signed.link._conn.WIRE_PROTOCOL_VERSION == "2.0"
        assert signed.link._conn.mav.signing.secret_key == key.secret
        assert signed.set_mode("GUIDED").success
        signed.close()
        assert key.timestamp_path.exists()  # persisted on close
        assert int(key.timestamp_path.read_text()) > 0


def test_badly_signed_link_is_refused_both_ways(vehicle_port: int, tmp_path: Path) -> None:
    good, bad = tmp_path / "good.key", tmp_path / "bad.key"
    good.write_bytes(bytes(range(32)))
    bad.write_bytes(bytes(range(1, 33)))
    with Served(make_server(vehicle_port, load_key(good))) as served:
        b = Bridge(BridgeConfig(connection_url=f"udpout:127.0.0.1:{vehicle_port}"), load_key(bad))
        pump(b, 1.5)
        assert not b.link_ok
        assert b.link.counters.bad_signature > 0
        assert served.server.counters[0].bad_signature > 0
        b.close()


def test_wrong_system_id_is_counted_and_never_trusted(vehicle_port: int, caplog: pytest.LogCaptureFixture) -> None:
    with Served(make_server(vehicle_port)), caplog.at_level(logging.WARNING):
        b = _bridge(vehicle_port, target_system=7)
        pump(b, 1.5)
        assert not b.link_ok
        assert b.counters.wrong_system > 0
        assert any("expected 7" in r.getMessage() for r in caplog.records)
        b.close()


def test_unreachable_url_reports_and_backs_off(caplog: pytest.LogCaptureFixture) -> None:
    port = free_udp_port()  # nobody listens there
    b = Bridge(BridgeConfig(connection_url=f"tcp:127.0.0.1:{port}", retry_min_s=0.1, retry_max_s=0.4))
    with caplog.at_level(logging.ERROR):
        pump(b, 1.2)
    assert not b.link_ok
    assert b.link.counters.open_failures >= 3
    errors = [r.getMessage() for r in caplog.records if r.levelno >= logging.ERROR]
    assert any(f"tcp:127.0.0.1:{port}" in e and "retrying in" in e for e in errors)
    b.close()


def test_silent_udp_peer_is_reported_unreachable(caplog: pytest.LogCaptureFixture) -> None:
    port = free_udp_port()
    b = Bridge(BridgeConfig(connection_url=f"udpout:127.0.0.1:{port}", connect_timeout_s=0.5, retry_min_s=0.1))
    with caplog.at_level(logging.ERROR):
        pump(b, 1.0)
    assert any("unreachable" in r.getMessage() for r in caplog.records)
    b.close()


def test_vehicle_that_goes_away_and_comes_back(vehicle_port: int, caplog: pytest.LogCaptureFixture) -> None:
    b = _bridge(vehicle_port, connect_timeout_s=0.5, retry_min_s=0.1, retry_max_s=0.2)
    with Served(make_server(vehicle_port)):
        assert wait_for(b, lambda: b.link_ok, 3.0)
        b.on_command(hover_command(1))
    with caplog.at_level(logging.ERROR):
        pump(b, 2.5)  # endpoint closed: link lost, reported unreachable, port reopened; nothing raises
    assert not b.link_ok
    assert any("HEARTBEAT lost" in r.getMessage() for r in caplog.records)
    assert any("unreachable" in r.getMessage() for r in caplog.records)
    with Served(make_server(vehicle_port)):
        assert wait_for(b, lambda: b.link_ok, 3.0)
    b.close()


@pytest.fixture(autouse=True)
def _no_leaked_threads() -> Iterator[None]:
    before = threading.active_count()
    yield
    assert threading.active_count() <= before + 1


def test_attitude_targets_need_guid_options_thrust_as_thrust(vehicle_port: int,
                                                             caplog: pytest.LogCaptureFixture) -> None:
    """ArduCopter's default GUID_OPTIONS (0) reads SET_ATTITUDE_TARGET's thrust as a climb rate: the bridge
    reads the parameter and flies no attitude target until bit 3 is set; it names the value to set."""
    with Served(make_server(vehicle_port, guid_options=0)), caplog.at_level(logging.ERROR):
        b = Bridge(BridgeConfig(connection_url=f"udpout:127.0.0.1:{vehicle_port}", setpoint_mode="attitude",  # type: ignore[arg-type]
                                hover_thrust=0.5))
        _arm_and_take_off(b)
        seq = [0]

        def command() -> None:
            seq[0] += 1
            b.on_command(hover_command(seq[0]))

        sent = b.counters.setpoints_sent
        pump(b, 1.0, command)
        assert b.counters.setpoints_sent == sent
        assert "GUID_OPTIONS=0 lacks bit 3" in caplog.text
        assert "set GUID_OPTIONS to 8" in caplog.text
        b.close()
