"""The fleet's process list: the one source of truth for what `./agri fleet`,
`./agri demo`, `./agri bench fleet` and the graph tests start.

ROS-free: :func:`build_processes` turns :class:`FleetOptions` into
:class:`ProcessSpec` rows (package, executable, ``--ros-args``), each started as
``ros2 run PKG EXE --ros-args ...`` (or the installed executable, the same file).
``scripts/fleet.sh`` prints them with ``python -m agri_bringup.fleet_cli`` and starts
them; Python callers start them with :func:`agri_common.launch.node_argv`.

Parameters come from ``config/fleet.yaml`` (``--params-file``, one section per node
name) plus the run-dependent overrides (``-p``) set here: fleet size, homes, seed,
field file, bag path.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from agri_bringup.errors import FleetConfigError
from agri_common.field import Field, load_field
from agri_common.launch import WORKSPACE_ROOT, ros_param_args

CONFIG_DIR = WORKSPACE_ROOT / "src" / "agri_bringup" / "config"
DEFAULT_PARAMS_FILE = CONFIG_DIR / "fleet.yaml"
DEFAULT_FLEET_FILE = CONFIG_DIR / "fleet_mavlink.yaml"
DEFAULT_FIELD_FILE = WORKSPACE_ROOT / "src" / "agri_planner" / "config" / "paper_sim_field.yaml"
HOME_Y_M = -10.0
"""Homes on a line 10 m south of the field (ENU y, m)."""
HOME_SPACING_M = 8.0
"""Distance between neighbouring homes (m): the formation's ``home_spacing_m``, >= the 4 m
minimum separation."""
HOME_CENTER_X_M = 75.0
"""ENU x of the middle of the home line (m): homes x = 59..91 m for 5 drones. The middle
of the paper's 150 m fields, where the formation's own default homes are (midway between
the route's start at x = 0 and its end at x = 150), so the transit out and the return
are equally short (mission 234 s instead of 248 s with homes at x = 3..27 m)."""
MAVLINK_SIM_BASE_PORT = 14560
MAVLINK_SIM_PORT_STEP = 10
MAVLINK_DESYNC_TOLERANCE_S = 1.0
"""MAVLink backends: how late (s) one drone may run while every pair keeps 4 m on the transit and
return (formation_node ``desync_tolerance_s``). A radio drop stops a drone ~1-2 s of reference
before the fleet hold has stopped the others; lockstep simulation cannot fall out of step (0)."""
MAVLINK_TURN_SPEED_MPS = 2.0
"""MAVLink backends: the turns' speed cap (planner ``turn_speed_mps``). The rigid formation turns
in trail, 6 m apart along one shape; a drone 1 s late closes by v x 1 s, so 2 m/s keeps 4 m."""
MAVLINK_TURN_CAP_FROM_DEG = 48.0
"""... only where the turn heads more than this from the passes (planner ``turn_cap_from_deg``):
nearer the passes' heading, neighbours' lines are >= 6 m x cos(48 deg) = 4 m apart across it."""


class Backend(enum.Enum):
    """What flies: the lockstep simulator, simulated MAVLink vehicles, or real aircraft."""

    SIM = "sim"
    MAVLINK_SIM = "mavlink-sim"
    MAVLINK = "mavlink"


class Layout(enum.Enum):
    """How the lockstep pair (sim backend) is laid out in processes."""

    SPLIT = "split"
    """``sim_node`` and ``controller_container``, one process each: the lockstep exchange crosses DDS"""
    COMPOSED = "composed"
    """both nodes in one ``lockstep_fleet`` process: the exchange is an in-process hand-over of the
    published bytes (agri_bringup.lockstep_fleet_node); both topics are still published"""


def auto_layout(bag_path: str, group: Group | None = None) -> Layout:
    """fleet.sh's default layout: COMPOSED; SPLIT when recording a fleet split across hosts.

    A composed, recorded run of the whole fleet hosts the recorder in the
    lockstep_fleet process, which writes the hot topics from its loop (none lost).
    A separate recorder process (rclpy executor: one message per subscription per
    wait, ~0.5 ms per wait) keeps up with ~1000 lockstep steps per wall second only:
    at the composed layout's 1500-2500 it lost 40-56 % of /fleet/state. With
    ``--group`` the recorder runs on the ground station, apart from the sim: there
    the split layout (~500-700 steps/s) loses none. See agri_bringup/README.md.
    """
    if bag_path and group not in (None, Group.ALL):
        return Layout.SPLIT
    return Layout.COMPOSED


class Group(enum.Enum):
    """Which host a process belongs to when the fleet is split across hosts."""

    ALL = "all"
    GROUND = "ground"
    """ground station: recorder, mission, formation, planner"""
    AIR = "air"
    """vehicle side: the sim (or MAVLink vehicles and bridges) and the controllers"""


GROUND_EXES = frozenset({"recorder_node", "mission_node", "formation_node", "planner_node"})


@dataclass(frozen=True)
class ProcessSpec:
    """One node process: ``ros2 run <pkg> <exe> --ros-args <ros_args>``; ``name`` names its log."""

    name: str
    pkg: str
    exe: str
    ros_args: tuple[str, ...]


@dataclass(frozen=True)
class FleetOptions:
    """One run of the fleet.

    ``solo_controllers``: drones flown by their own ``controller_node`` process
    (namespace ``/drone_<i>``) instead of the shared ``controller_container``
    (the fault test kills one of them). ``bag_path`` empty: no recorder.
    ``group``: only the ground-station or only the vehicle-side processes (the
    fleet split across hosts; see README "Several hosts"). ``layout``: the sim
    and the container in two processes or in one (sim backend); the default here
    is ``SPLIT`` so that Python callers that address the ``sim`` and
    ``controller_container`` processes by name keep working, while ``fleet.sh``
    (fleet_cli) defaults to :func:`auto_layout`.
    """

    backend: Backend = Backend.SIM
    n_drones: int = 5
    field_file: Path = DEFAULT_FIELD_FILE
    params_file: Path = DEFAULT_PARAMS_FILE
    fleet_file: Path = DEFAULT_FLEET_FILE
    bag_path: str = ""
    seed: int = 0
    solo_controllers: tuple[int, ...] = ()
    summary_file: str = ""
    measure_roundtrip: bool = False
    exit_on_complete: bool = True
    max_sim_time_s: float = 0.0
    max_real_time_factor: float = 0.0
    """Sim backend: the lockstep runs at most this much faster than the wall clock (0: no limit)."""
    group: Group = Group.ALL
    layout: Layout = Layout.SPLIT
    link_outages: tuple[str, ...] = ()
    """mavlink-sim backend: ``DRONE:START_S:DURATION_S`` radio dropouts of the simulated vehicles."""

    def __post_init__(self) -> None:
        if self.link_outages and self.backend is not Backend.MAVLINK_SIM:
            raise FleetConfigError("link outages are fault injection of the mavlink-sim backend's vehicles")
        for text in self.link_outages:
            parts = text.split(":")
            try:
                drone, start_s, duration_s = int(parts[0]), float(parts[1]), float(parts[2])
            except (ValueError, IndexError):
                raise FleetConfigError(f"link outage {text!r}: expected DRONE:START_S:DURATION_S") from None
            if len(parts) != 3 or not 0 <= drone < self.n_drones or not duration_s > 0.0 or not start_s >= 0.0:
                raise FleetConfigError(f"link outage {text!r}: needs a drone of the fleet, a start >= 0 and a "
                                       "duration > 0")
        if not 1 <= self.n_drones <= 64:
            raise FleetConfigError(f"n_drones must be in 1..64, got {self.n_drones}")
        bad = [i for i in self.solo_controllers if not 0 <= i < self.n_drones]
        if bad:
            raise FleetConfigError(f"solo_controllers {bad} are not drones of a fleet of {self.n_drones}")
        if not self.params_file.is_file():
            raise FleetConfigError(f"{self.params_file}: parameter file not found")
        if not self.max_real_time_factor >= 0.0 or self.max_real_time_factor == float("inf"):
            raise FleetConfigError(f"max real-time factor must be finite and >= 0, got {self.max_real_time_factor}")
        if self.max_real_time_factor > 0.0 and self.backend is not Backend.SIM:
            raise FleetConfigError("a max real-time factor applies to the sim backend only (MAVLink runs in real time)")


def homes_m(n_drones: int) -> np.ndarray:
    """(n, 3) ENU homes on the ground: a line at y = HOME_Y_M centred on HOME_CENTER_X_M."""
    homes = np.zeros((n_drones, 3))
    homes[:, 0] = HOME_CENTER_X_M + (np.arange(n_drones) - (n_drones - 1) / 2.0) * HOME_SPACING_M
    homes[:, 1] = HOME_Y_M
    return homes


def check_field(path: Path) -> Field:
    """Load the field file or raise FleetConfigError naming the file and the problem.

    The fleet refuses to take off on a broken field: nothing is started.
    """
    try:
        return load_field(path)
    except (OSError, ValueError) as exc:
        raise FleetConfigError(f"refusing to take off: field file {path}: {exc}") from exc


def field_origin_params(fld: Field, path: Path) -> dict[str, object]:
    """The bridges' ``field_origin_*`` parameters for real aircraft, from the field's WGS84 origin.

    Each real vehicle reports its position from its own EKF origin (where it first had GPS); the bridge
    places it in the field frame from that origin and the field's (:mod:`agri_mavlink_bridge.vehicle_frame`).
    A field without an origin cannot place them: refused, nothing is started."""
    if fld.origin is None:
        raise FleetConfigError(
            f"refusing to take off: field file {path} has no WGS84 origin, so real vehicles, each in the local "
            "frame of its own EKF origin, cannot be placed on the field: use a GeoJSON field or add "
            "'origin: {lat_deg: ..., lon_deg: ...}' (the field frame's (0, 0)) to the YAML field")
    return _origin_params(fld.origin.lat_deg, fld.origin.lon_deg)


def _origin_params(lat_deg: float, lon_deg: float) -> dict[str, object]:
    return {"field_origin_lat_deg": float(lat_deg), "field_origin_lon_deg": float(lon_deg)}


def sim_field_origin_params(fld: Field) -> dict[str, object]:
    """``field_origin_*`` for the simulated vehicles and their bridges: the field's WGS84 origin, or the
    simulator's default (:class:`agri_sim.mavlink_vehicle_streams.GeoHome`) for a field without one."""
    if fld.origin is not None:
        return _origin_params(fld.origin.lat_deg, fld.origin.lon_deg)
    from agri_sim.mavlink_vehicle_streams import GeoHome

    home = GeoHome()
    return _origin_params(home.lat_deg, home.lon_deg)


def load_fleet_urls(path: Path, n_drones: int) -> list[str]:
    """Per-drone MAVLink URLs from a fleet file (``drones: [{id, url}, ...]``)."""
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise FleetConfigError(f"{path}: cannot read fleet file: {exc}") from exc
    rows = doc.get("drones") if isinstance(doc, dict) else None
    if not isinstance(rows, list):
        raise FleetConfigError(f"{path}: expected a mapping with a 'drones' list")
    urls: dict[int, str] = {}
    for row in rows:
        if not isinstance(row, dict) or not isinstance(row.get("id"), int) or not isinstance(row.get("url"), str):
            raise FleetConfigError(f"{path}: each drone needs an integer 'id' and a string 'url', got {row!r}")
        urls[row["id"]] = row["url"]
    missing = [i for i in range(n_drones) if i not in urls]
    if missing:
        raise FleetConfigError(f"{path}: no url for drones {missing}")
    return [urls[i] for i in range(n_drones)]


def _spec(name: str, pkg: str, exe: str, opts: FleetOptions, params: dict[str, object], *,
          namespace: str | None = None) -> ProcessSpec:
    args = ["--params-file", str(opts.params_file), *ros_param_args(params, namespace)]
    return ProcessSpec(name, pkg, exe, tuple(args))


def build_processes(opts: FleetOptions) -> list[ProcessSpec]:
    """The processes of one run, in start order (recorder first, so it sees everything)."""
    n = opts.n_drones
    homes = homes_m(n)
    ids = list(range(n))
    out: list[ProcessSpec] = []
    lockstep = opts.backend is Backend.SIM
    # Without the lockstep sim nothing publishes /clock: the MAVLink backends run on wall time.
    wall_time: dict[str, object] = {} if lockstep else {"use_sim_time": False}
    shared = [i for i in ids if i not in opts.solo_controllers] if lockstep else []
    composed = lockstep and bool(shared) and opts.layout is Layout.COMPOSED
    # A composed whole-fleet run records in the lockstep_fleet process (it writes the hot topics from its loop)
    in_process_recorder = bool(opts.bag_path) and composed and opts.group is Group.ALL
    if opts.bag_path and not in_process_recorder:
        out.append(_spec("recorder", "agri_bringup", "recorder_node", opts, {"bag_path": opts.bag_path, **wall_time}))
    out.append(_spec("mission", "agri_bringup", "mission_node", opts, {
        "n_drones": n, "summary_file": opts.summary_file, "measure_roundtrip": opts.measure_roundtrip,
        "exit_on_complete": opts.exit_on_complete, "max_sim_time_s": float(opts.max_sim_time_s),
        "use_sim_time": False,  # its sim time comes from the status stamps, not from a /clock callback per step
        "status_clock": "sim" if lockstep else "wall",
        # MAVLink vehicles start together: one /fleet/start once every bridge is at its take-off height
        "start_barrier": not lockstep,
        # ... and hold as one: a drone that stops flying its reference stops the fleet's reference clock
        "fleet_hold": not lockstep,
    }))
    sim_params: dict[str, object] = {
        "n_drones": n, "seed": opts.seed, "initial_positions": [float(v) for v in homes.reshape(-1)],
        "max_real_time_factor": float(opts.max_real_time_factor),
    }
    if opts.bag_path and not in_process_recorder:
        sim_params["wait_for_subscribers"] = ["recorder"]  # the bag starts at state 0, however late DDS matches
    if composed:
        recording = {"record": True, "bag_path": opts.bag_path} if in_process_recorder else {}
        out.append(_spec("lockstep_fleet", "agri_bringup", "lockstep_fleet", opts,
                         {**sim_params, "drone_ids": shared, **recording}))
    elif lockstep:
        out.append(_spec("sim", "agri_sim", "sim_node", opts, sim_params))
    else:
        if opts.backend is Backend.MAVLINK_SIM:
            # as real aircraft: each simulated vehicle's EKF origin is its home, and the bridges place them on the
            # field from the field's origin (the simulator's default one for a field without)
            placement = sim_field_origin_params(check_field(opts.field_file))
            out.append(_spec("mavlink_vehicle", "agri_sim", "mavlink_vehicle", opts, {
                "n_drones": n, "seed": opts.seed, "homes_m": [float(v) for v in homes.reshape(-1)],
                "base_port": MAVLINK_SIM_BASE_PORT, "port_step": MAVLINK_SIM_PORT_STEP, "boot": "quick",
                "ekf_origin_at_home": True, **placement,
                **({"link_outages": ",".join(opts.link_outages)} if opts.link_outages else {}),
            }))
            urls = [f"udpout:127.0.0.1:{MAVLINK_SIM_BASE_PORT + i * MAVLINK_SIM_PORT_STEP}" for i in ids]
        else:
            urls = load_fleet_urls(opts.fleet_file, n)
            placement = field_origin_params(check_field(opts.field_file), opts.field_file)
        for i, url in enumerate(urls):
            out.append(_spec(f"bridge_{i}", "agri_mavlink_bridge", "bridge_node", opts, {
                "drone_id": i, "connection_url": url, "target_system": i + 1,
                # simulated vehicles only: the bridge arms, takes off and lands by itself
                "auto_start": opts.backend is Backend.MAVLINK_SIM,
                "wait_for_fleet_start": True,  # real ones too: the operator's take-off, then one start
                # the autopilot's own geofence from the field and each drone's plan; no flight without it
                "fence_field_file": str(opts.field_file),
                **placement,
            }, namespace=f"/drone_{i}"))
    if shared and not composed:
        out.append(_spec("controller_container", "agri_smc_controller", "controller_container", opts,
                         {"drone_ids": shared}))
    for i in ids:
        if i in shared:
            continue
        params: dict[str, object] = {"drone_id": i, "lockstep": lockstep, **wall_time}
        if not lockstep:
            params["state_topic"] = "state"
            params["start_from_vehicle"] = True  # the bridge's reference_start: status and spray run with the flight
        out.append(_spec(f"controller_{i}", "agri_smc_controller", "controller_node", opts, params,
                         namespace=f"/drone_{i}"))
    out.append(_spec("formation", "agri_formation", "formation_node", opts, {
        "n_drones": n, "homes_x_m": [float(v) for v in homes[:, 0]], "homes_y_m": [float(v) for v in homes[:, 1]],
        # MAVLink vehicles can fall out of step (a radio drop before the fleet hold stops the others):
        # transit and return legs keep the separation with one drone 1 s late
        "desync_tolerance_s": 0.0 if lockstep else MAVLINK_DESYNC_TOLERANCE_S,
    }))
    out.append(_spec("planner", "agri_planner", "planner_node", opts, {
        "field_file": str(opts.field_file), "n_drones": n,
        # ... and the turns, flown in trail by the rigid formation, at (6 m lanes - 4 m) / 1 s
        "turn_speed_mps": 0.0 if lockstep else MAVLINK_TURN_SPEED_MPS,
        "turn_cap_from_deg": 0.0 if lockstep else MAVLINK_TURN_CAP_FROM_DEG,
    }))
    if opts.group is Group.ALL:
        return out
    ground = opts.group is Group.GROUND
    return [p for p in out if (p.exe in GROUND_EXES) == ground]
