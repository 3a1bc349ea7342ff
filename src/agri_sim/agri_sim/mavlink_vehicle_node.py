"""mavlink_vehicle: the simulated fleet behind MAVLink 2 ports, behaving as ArduPilot Copter.

Thin ROS wrapper of :class:`agri_sim.mavlink_vehicle_server.VehicleServer`: it
declares the parameters, builds the server, and interleaves rclpy spinning with
``server.service()``. Drone ``i`` listens on ``udpin:<bind_address>:<base_port +
i * port_step>`` with MAVLink system id ``first_system_id + i``.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from agri_common.errors import FieldError
from agri_common.field import optional_geo_origin
from agri_mavlink_bridge.errors import SigningKeyError
from agri_mavlink_bridge.signing import load_key
from agri_sim.disturbance import DisturbanceConfig
from agri_sim.errors import SimConfigError
from agri_sim.mavlink_vehicle_config import SPRAYER_TUNE, BootTimeline, CopterParams, EndpointConfig, parse_parm_file
from agri_sim.mavlink_vehicle_server import LinkOutage, ServerConfig, VehicleServer
from agri_sim.mavlink_vehicle_streams import GeoHome

PARAMS: dict[str, tuple[Any, str]] = {
    "n_drones": (1, "number of simulated vehicles (one MAVLink port each)"),
    "bind_address": ("127.0.0.1", "address the ports bind to (loopback by default)"),
    "base_port": (14560, "UDP port of drone 0"),
    "port_step": (10, "port increment per drone"),
    "first_system_id": (1, "MAVLink system id of drone 0 (drone i: first_system_id + i)"),
    "homes_m": ([0.0], "ENU home positions x0,y0,z0,x1,... (m); [0.0]: a line 6 m apart at y = -10 m"),
    "speedup": (1.0, "vehicle time / wall time, as SITL --speedup"),
    "boot": ("ardupilot", "boot timeline: 'ardupilot' (as the reference SITL: arming after ~41 s) or 'quick' (2 s)"),
    "guid_options": (0, "ArduCopter GUID_OPTIONS: 8 makes SET_ATTITUDE_TARGET thrust a thrust, else a climb rate"),
    "hover_thrust": (0.5, "MOT_THST_HOVER: normalised thrust at hover"),
    "tune": ("sprayer", "position-controller tuning: 'sprayer' (SPRAYER_TUNE, for the formation's 7 m/s and "
                        "4 m/s^2 references) or 'arducopter' (ArduCopter 4.6 defaults)"),
    "params_file": ("", "ArduPilot parameter file (NAME VALUE lines) applied over the tune, as SITL --defaults"),
    "disturbance": ("default", "'default' (3 m/s wind, gusts, drag) or 'calm'"),
    "seed": (0, "disturbance seed"),
    "link_outages": ("", "fault injection: radio dropouts DRONE:START_S:DURATION_S[,...], both ways, START_S "
                         "counted from the drone's first setpoint (its flight on the reference) ('' = none)"),
    "key_file": ("", "MAVLink 2 signing key file; when set, unsigned or badly signed packets are refused"),
    "ekf_origin_at_home": (False, "as real vehicles: each one's EKF origin (LOCAL_POSITION_NED, targets, "
                                  "GPS_GLOBAL_ORIGIN) at its home; false: all at the field frame's origin"),
    "field_origin_lat_deg": (math.nan, "WGS84 latitude of the field frame's origin (deg); NaN: 34.7512, as the "
                                       "reference SITL session's home"),
    "field_origin_lon_deg": (math.nan, "WGS84 longitude of the field frame's origin (deg); NaN: 113.6205"),
}


class MavlinkVehicleNode(Node):
    """Parameters -> VehicleServer (all fixed at start)."""

    def __init__(self) -> None:
        super().__init__("mavlink_vehicle")
        for name, (default, text) in PARAMS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text))
        self.add_on_set_parameters_callback(
            lambda ps: SetParametersResult(successful=False, reason="mavlink_vehicle parameters are fixed at start"))
        p = {name: self.get_parameter(name).value for name in PARAMS}
        n = int(p["n_drones"])
        if n < 1:
            raise SimConfigError(f"n_drones={n} must be >= 1")
        homes = [float(v) for v in p["homes_m"]]
        if homes == [0.0]:
            homes_t = tuple((6.0 * i - 3.0 * (n - 1), -10.0, 0.0) for i in range(n))
        elif len(homes) == 3 * n:
            homes_t = tuple((homes[3 * i], homes[3 * i + 1], homes[3 * i + 2]) for i in range(n))
        else:
            raise SimConfigError(f"homes_m has {len(homes)} values, expected 3 * n_drones = {3 * n}")
        boot = {"ardupilot": BootTimeline(), "quick": BootTimeline.quick()}.get(str(p["boot"]))
        if boot is None:
            raise SimConfigError(f"boot={p['boot']!r} must be 'ardupilot' or 'quick'")
        dist = {"default": DisturbanceConfig(), "calm": DisturbanceConfig.calm()}.get(str(p["disturbance"]))
        if dist is None:
            raise SimConfigError(f"disturbance={p['disturbance']!r} must be 'default' or 'calm'")
        tune = {"sprayer": SPRAYER_TUNE, "arducopter": {}}.get(str(p["tune"]))
        if tune is None:
            raise SimConfigError(f"tune={p['tune']!r} must be 'sprayer' or 'arducopter'")
        overrides = parse_parm_file(str(p["params_file"])) if p["params_file"] else {}
        cp = CopterParams(**{**tune, "GUID_OPTIONS": float(p["guid_options"]),
                             "MOT_THST_HOVER": float(p["hover_thrust"]), **overrides})
        endpoints = tuple(
            EndpointConfig(url=f"udpin:{p['bind_address']}:{int(p['base_port']) + i * int(p['port_step'])}",
                           system_id=int(p["first_system_id"]) + i, params=cp, boot=boot,
                           ekf_origin_at_home=bool(p["ekf_origin_at_home"]))
            for i in range(n))
        try:
            origin = optional_geo_origin(p["field_origin_lat_deg"], p["field_origin_lon_deg"])
        except FieldError as exc:
            raise SimConfigError(str(exc)) from exc
        geo = GeoHome() if origin is None else GeoHome(origin.lat_deg, origin.lon_deg, GeoHome().alt_m)
        key = load_key(p["key_file"]) if p["key_file"] else None
        outages = tuple(LinkOutage.parse(x.strip()) for x in str(p["link_outages"]).split(",") if x.strip())
        self.server = VehicleServer(ServerConfig(endpoints=endpoints, homes_enu_m=homes_t,
                                                 speedup=float(p["speedup"]), disturbance=dist,
                                                 seed=int(p["seed"]), link_outages=outages, geo_origin=geo), key)
        self.server.start()
        self.get_logger().info(
            f"{n} simulated ArduCopter(s) on {', '.join(e.url for e in endpoints)}, speedup {p['speedup']}, "
            f"boot {p['boot']}, tune {p['tune']}{' + ' + str(p['params_file']) if p['params_file'] else ''}, "
            f"signing {'on' if key else 'off'}")


def main(args: list[str] | None = None) -> None:
    """Entry point ``mavlink_vehicle``."""
    rclpy.init(args=args)
    node: MavlinkVehicleNode | None = None
    try:
        node = MavlinkVehicleNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok():
            wait_s = node.server.service(time.monotonic())
            try:
                executor.spin_once(timeout_sec=min(wait_s, 0.002))
            except RCLError:
                if rclpy.ok():
                    raise
                break  # SIGINT shut the context down between the check and the spin: a normal stop
    except (SimConfigError, SigningKeyError, OSError) as exc:
        print(f"mavlink_vehicle: {exc}", file=sys.stderr)
        sys.exit(2)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.server.close()
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
