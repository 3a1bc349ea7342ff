"""Graph test: bridge_node against the mavlink_vehicle node, both as separate processes, signed link."""

from __future__ import annotations

import socket
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from agri_common.launch import NodeProcess, node_argv, ros_param_args
from agri_msgs.msg import DroneState
from agri_msgs.srv import SetMode, Takeoff, Trigger

pytestmark = pytest.mark.graph
SIM_FIELD = Path(__file__).resolve().parents[2] / "agri_planner" / "config" / "paper_sim_field.yaml"
"""A field without a WGS84 origin."""
SECRET = bytes(range(7, 39))


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Probe:
    def __init__(self) -> None:
        self.node = Node("bridge_node_probe")
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)
        self.states: list[Any] = []
        self.node.create_subscription(DroneState, "/drone_3/state", self.states.append, 10)

    def spin_until(self, cond: Callable[[], bool], timeout_s: float) -> bool:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.05)
            if cond():
                return True
        return False

    def call(self, srv_type: Any, name: str, request: Any, timeout_s: float = 10.0) -> Any:
        cli = self.node.create_client(srv_type, name)
        assert cli.wait_for_service(timeout_sec=10.0), name
        fut = cli.call_async(request)
        self.ex.spin_until_future_complete(fut, timeout_sec=timeout_s)
        assert fut.done(), f"{name} did not answer"
        return fut.result()


@pytest.fixture
def graph(tmp_path: Path) -> Iterator[tuple[Probe, NodeProcess, Path]]:
    key = tmp_path / "fleet.key"
    key.write_bytes(SECRET)
    key.chmod(0o600)
    port = _free_port()
    vehicle = NodeProcess(node_argv("agri_sim", "mavlink_vehicle", ros_args=ros_param_args({
        "boot": "quick", "disturbance": "calm", "base_port": port, "key_file": str(key)})),
        tmp_path / "vehicle.log").start()
    bridge = NodeProcess(node_argv("agri_mavlink_bridge", "bridge_node", ros_args=ros_param_args({
        "drone_id": 3, "connection_url": f"udpout:127.0.0.1:{port}", "key_file": str(key)},
        namespace="/drone_3")), tmp_path / "bridge.log").start()
    rclpy.init()
    probe = Probe()
    try:
        yield probe, bridge, key
    finally:
        probe.node.destroy_node()
        rclpy.try_shutdown()
        bridge.stop()
        vehicle.stop()


def test_services_state_and_parameters_over_a_signed_link(graph: tuple[Probe, NodeProcess, Path]) -> None:
    probe, bridge, key = graph
    # 60 s: a vehicle whose sim kernels are not in numba's cache compiles them first (~20 s)
    assert probe.spin_until(lambda: bool(probe.states) and probe.states[-1].link_ok, 60.0), bridge.output()
    s = probe.states[-1]
    assert s.drone_id == 3
    assert s.mode == "STABILIZE"
    assert not s.armed
    assert s.header.frame_id == "map"
    assert probe.call(SetMode, "/drone_3/set_mode", SetMode.Request(mode="GUIDED")).success
    bogus = probe.call(SetMode, "/drone_3/set_mode", SetMode.Request(mode="WARP"))
    assert not bogus.success
    assert "unknown ArduCopter mode" in bogus.message
    armed = False
    end = time.monotonic() + 6.0
    while not armed and time.monotonic() < end:
        armed = probe.call(Trigger, "/drone_3/arm", Trigger.Request()).success
    assert armed
    assert probe.call(Takeoff, "/drone_3/takeoff", Takeoff.Request(altitude_m=3.0)).success
    assert probe.spin_until(lambda: probe.states[-1].position.z > 2.7, 10.0)
    assert probe.states[-1].armed
    assert probe.states[-1].mode == "GUIDED"

    params = AsyncParameterClient(probe.node, "/drone_3/bridge")
    assert params.wait_for_services(timeout_sec=5.0)
    for value, ok, reason in ((Parameter("setpoint_rate_hz", value=5.0), False, ">= 10"),
                              (Parameter("connection_url", value="tcp:127.0.0.1:1"), False, "fixed at start"),
                              (Parameter("setpoint_rate_hz", value=25.0), True, "")):
        fut = params.set_parameters([value])
        probe.ex.spin_until_future_complete(fut, timeout_sec=5.0)
        result = fut.result().results[0]
        assert result.successful is ok
        assert reason in result.reason
    fut = params.get_parameters(["key_file", "link_id", "setpoint_rate_hz"])
    probe.ex.spin_until_future_complete(fut, timeout_sec=5.0)
    values = fut.result().values
    assert values[0].string_value == str(key)  # the path, never the key
    assert values[2].double_value == 25.0

    assert probe.call(Trigger, "/drone_3/land", Trigger.Request()).success
    assert probe.spin_until(lambda: probe.states[-1].mode == "LAND", 3.0)
    bridge.stop()
    log = bridge.output()
    assert "signing on" in log
    for secret_form in (SECRET.hex(), SECRET.hex().upper(), repr(SECRET), str(list(SECRET))):
        assert secret_form not in log
    assert key.with_name(key.name + ".timestamp").exists()


@pytest.mark.parametrize(("params", "needle"), [
    ({"field_origin_lat_deg": 34.75}, "must be set together"),
    ({"field_origin_lat_deg": 95.0, "field_origin_lon_deg": 113.6}, "not a WGS84"),
    ({"setpoint_rate_hz": 1.0}, "setpoint_rate_hz"),
    ({"fence_field_file": "/nonexistent/field.yaml"}, "fence_field_file /nonexistent/field.yaml"),
    ({"fence_field_file": str(SIM_FIELD)}, "no WGS84 origin"),
])
def test_bad_parameters_exit_2_with_one_line(params: dict[str, object], needle: str) -> None:
    import subprocess

    run = subprocess.run(node_argv("agri_mavlink_bridge", "bridge_node", ros_args=ros_param_args(params)),
                         capture_output=True, text=True, timeout=60, check=False)
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    assert run.returncode == 2, run.stderr
    assert len(lines) == 1, run.stderr  # no traceback from the half-built node's shutdown
    assert needle in lines[0]
