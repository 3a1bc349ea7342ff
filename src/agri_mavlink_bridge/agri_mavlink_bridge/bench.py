"""``./agri bench mavlink --json OUT``: 5 bridges against 5 simulated ArduCopters over loopback.

The vehicle endpoint (:class:`agri_sim.mavlink_vehicle_server.VehicleServer`,
5 drones, quick boot) runs in this process; the 5 ``bridge_node`` processes run
as ``ros2 run`` would start them, in attitude mode at ``setpoint_rate_hz``. A probe node here sends hover
commands at 50 Hz, switches every drone to GUIDED and measures:

- ``setpoint_rate_hz``: setpoints the vehicle received per second, per drone;
- ``telemetry_latency_ms``: from the endpoint sending LOCAL_POSITION_NED to the
  probe receiving the DroneState the bridge publishes for it (one state per
  LOCAL_POSITION_NED; each state is matched to the latest earlier send);
- ``link_loss_detect_s``: from closing the endpoint's sockets to the state
  reporting ``link_ok = false`` (and from the last HEARTBEAT sent).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agri_mavlink_bridge.config import BridgeConfig

N_DRONES = 5
MEASURE_S = 10.0
BASE_PORT = 14700


@dataclass
class _Probe:
    sent: list[list[float]] = field(default_factory=lambda: [[] for _ in range(N_DRONES)])
    heartbeats: list[list[float]] = field(default_factory=lambda: [[] for _ in range(N_DRONES)])
    states: list[list[tuple[float, bool]]] = field(default_factory=lambda: [[] for _ in range(N_DRONES)])


def _latencies_ms(sent: list[float], received: list[float]) -> list[float]:
    s = np.asarray(sent)
    out = []
    for t in received:
        k = int(np.searchsorted(s, t, side="right")) - 1
        if k >= 0:
            out.append((t - s[k]) * 1000.0)
    return out


def run(out: Path, setpoint_rate_hz: float, measure_s: float) -> dict[str, Any]:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from agri_common.launch import NodeProcess, node_argv, ros_param_args
    from agri_common.msg_convert import command_to_msg
    from agri_common.types import ControlCommand
    from agri_msgs.msg import DroneCommand, DroneState
    from agri_msgs.srv import SetMode
    from agri_sim.disturbance import DisturbanceConfig
    from agri_sim.mavlink_vehicle_config import BootTimeline, CopterParams, EndpointConfig
    from agri_sim.mavlink_vehicle_server import ServerConfig, VehicleServer

    probe = _Probe()
    # GUID_OPTIONS 8: the attitude targets' thrust is a thrust (the bridge flies no attitude target otherwise)
    eps = tuple(EndpointConfig(url=f"udpin:127.0.0.1:{BASE_PORT + 10 * i}", system_id=i + 1,
                               boot=BootTimeline.quick(), params=CopterParams(GUID_OPTIONS=8.0))
                for i in range(N_DRONES))
    homes = tuple((6.0 * i, -10.0, 0.0) for i in range(N_DRONES))
    server = VehicleServer(ServerConfig(endpoints=eps, homes_enu_m=homes, disturbance=DisturbanceConfig.calm()))

    def on_sent(i: int, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "LOCAL_POSITION_NED":
            probe.sent[i].append(time.monotonic())
        elif kind == "HEARTBEAT":
            probe.heartbeats[i].append(time.monotonic())

    server.on_sent = on_sent
    stop = threading.Event()

    def serve() -> None:
        while not stop.is_set():
            time.sleep(min(server.service(), 0.001))

    logdir = Path(tempfile.mkdtemp(prefix="agri-bench-mavlink-"))
    server.start()
    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    bridges = [NodeProcess(node_argv("agri_mavlink_bridge", "bridge_node", ros_args=ros_param_args({
        "drone_id": i, "connection_url": f"udpout:127.0.0.1:{BASE_PORT + 10 * i}", "target_system": i + 1,
        "setpoint_mode": "attitude", "setpoint_rate_hz": setpoint_rate_hz}, namespace=f"/drone_{i}")),
        logdir / f"bridge_{i}.log").start() for i in range(N_DRONES)]
    rclpy.init()
    node = rclpy.create_node("bench_mavlink_probe")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    pubs = [node.create_publisher(DroneCommand, f"/drone_{i}/command", 10) for i in range(N_DRONES)]
    for i in range(N_DRONES):
        node.create_subscription(DroneState, f"/drone_{i}/state",
                                 lambda m, i=i: probe.states[i].append((time.monotonic(), bool(m.link_ok))), 50)
    z = np.zeros(3)
    hover = command_to_msg(ControlCommand(z, 40.0 * 9.80665, z, np.array([0.0, 0.0, math.pi / 2])), 0)
    node.create_timer(0.02, lambda: [p.publish(hover) for p in pubs])
    try:
        end = time.monotonic() + 20.0
        while time.monotonic() < end and not all(s and s[-1][1] for s in probe.states):
            ex.spin_once(timeout_sec=0.05)
        for i in range(N_DRONES):
            cli = node.create_client(SetMode, f"/drone_{i}/set_mode")
            cli.wait_for_service(timeout_sec=5.0)
            fut = cli.call_async(SetMode.Request(mode="GUIDED"))
            ex.spin_until_future_complete(fut, timeout_sec=5.0)
        t0 = time.monotonic()
        sp0 = [c.setpoints for c in server.counters]
        n_states0 = [len(s) for s in probe.states]
        while time.monotonic() < t0 + measure_s:
            ex.spin_once(timeout_sec=0.01)
        window = time.monotonic() - t0
        rates = [(c.setpoints - s0) / window for c, s0 in zip(server.counters, sp0, strict=True)]
        lat: list[float] = []
        for i in range(N_DRONES):
            recv = [t for t, _ok in probe.states[i][n_states0[i]:]]
            lat += _latencies_ms(probe.sent[i], recv)
        stop.set()
        thread.join(timeout=5)
        server.close()
        t_cut = time.monotonic()
        detect: list[float] = []
        since_hb: list[float] = []
        end = t_cut + 5.0
        pending = set(range(N_DRONES))
        while pending and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
            for i in list(pending):
                lost = [t for t, ok in probe.states[i] if t > t_cut and not ok]
                if lost:
                    detect.append(lost[0] - t_cut)
                    hb = [t for t in probe.heartbeats[i] if t <= t_cut]
                    since_hb.append(lost[0] - hb[-1])
                    pending.discard(i)
    finally:
        for b in bridges:
            b.stop()
        node.destroy_node()
        rclpy.try_shutdown()
        stop.set()
        thread.join(timeout=5)
        server.close()
    lat_sorted = sorted(lat)
    result = {
        "n_drones": N_DRONES,
        "setpoint_rate_hz": {"requested": setpoint_rate_hz, "per_drone": [round(r, 2) for r in rates],
                             "min": round(min(rates), 2)},
        "telemetry_latency_ms": {
            "median": round(statistics.median(lat_sorted), 3),
            "p99": round(lat_sorted[min(len(lat_sorted) - 1, int(0.99 * len(lat_sorted)))], 3),
            "samples": len(lat_sorted)},
        "link_loss_detect_s": {
            "from_cut": [round(d, 3) for d in detect], "from_last_heartbeat": [round(d, 3) for d in since_hb],
            "max_from_last_heartbeat": round(max(since_hb), 3) if since_hb else None,
            "heartbeat_timeout_s": 1.5, "undetected": N_DRONES - len(detect)},
        "measure_s": round(window, 2),
        "logs": str(logdir),
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    return result


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``./agri bench mavlink``."""
    ap = argparse.ArgumentParser(prog="agri bench mavlink", description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, required=True, help="where to write the results")
    ap.add_argument("--setpoint-rate-hz", type=float, default=BridgeConfig().setpoint_rate_hz,
                    help="bridge setpoint rate (default: the bridge's, 50 Hz)")
    ap.add_argument("--measure-s", type=float, default=MEASURE_S)
    args = ap.parse_args(argv)
    r = run(args.json, args.setpoint_rate_hz, args.measure_s)
    sp, lat, ll = r["setpoint_rate_hz"], r["telemetry_latency_ms"], r["link_loss_detect_s"]
    print(f"setpoints: {sp['per_drone']} Hz (asked {sp['requested']:g}); telemetry latency median "
          f"{lat['median']:.2f} ms, p99 {lat['p99']:.2f} ms ({lat['samples']} states); link loss detected "
          f"{ll['from_cut']} s after the cut, <= {ll['max_from_last_heartbeat']} s after the last HEARTBEAT")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
