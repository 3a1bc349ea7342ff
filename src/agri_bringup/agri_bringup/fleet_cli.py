"""Print the fleet's process list for ``scripts/fleet.sh`` (one shell-quoted line each).

    python -m agri_bringup.fleet_cli [--backend sim|mavlink-sim|mavlink] [--drones N]
        [--field FILE] [--params FILE] [--fleet-file FILE] [--bag DIR] [--seed S]
        [--solo-controllers 0,3] [--summary FILE] [--measure-roundtrip] [--no-exit]
        [--max-sim-time S] [--max-rtf R] [--group all|ground|air] [--layout auto|composed|split]

Each line is ``NAME PKG EXE ROS_ARGS...`` (shlex-quoted). The field file is loaded
first: a broken field prints one line naming the file and the problem and exits 2,
so the fleet never takes off with it.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from agri_bringup.errors import FleetConfigError
from agri_bringup.fleet import (
    DEFAULT_FIELD_FILE,
    DEFAULT_FLEET_FILE,
    DEFAULT_PARAMS_FILE,
    Backend,
    FleetOptions,
    Group,
    Layout,
    auto_layout,
    build_processes,
    check_field,
)


def _ids(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(t) for t in text.split(",") if t.strip())
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected comma-separated drone indices, got {text!r}") from exc


def parser() -> argparse.ArgumentParser:
    """Command-line options shared by fleet.sh, the demo and the bench."""
    p = argparse.ArgumentParser(prog="agri fleet", description="start the fleet as separate node processes")
    p.add_argument("--backend", choices=[b.value for b in Backend], default=Backend.SIM.value)
    p.add_argument("--drones", type=int, default=5, help="fleet size (default 5)")
    p.add_argument("--field", type=Path, default=DEFAULT_FIELD_FILE, help="field file (YAML or GeoJSON)")
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS_FILE, help="ROS 2 params file")
    p.add_argument("--fleet-file", type=Path, default=DEFAULT_FLEET_FILE, help="per-drone URLs (mavlink backend)")
    p.add_argument("--bag", default="", help="record to this bag directory ('' = no recorder)")
    p.add_argument("--seed", type=int, default=0, help="disturbance seed of the simulation")
    p.add_argument("--solo-controllers", type=_ids, default=(), help="drones with their own controller_node")
    p.add_argument("--summary", default="", help="mission_node writes its JSON summary here")
    p.add_argument("--measure-roundtrip", action="store_true", help="mission_node times the control step")
    p.add_argument("--no-exit", action="store_true", help="keep running after every drone landed")
    p.add_argument("--group", choices=[g.value for g in Group], default=Group.ALL.value,
                   help="only the ground-station or the vehicle-side processes (several hosts)")
    p.add_argument("--max-sim-time", type=float, default=0.0, help="end the run at this sim time (s; 0: none)")
    p.add_argument("--max-rtf", type=float, default=0.0,
                   help="sim backend: run at most R times faster than real time (1: watch it live; 0: no limit)")
    p.add_argument("--link-outage", action="append", default=[], metavar="DRONE:START_S:DURATION_S",
                   help="mavlink-sim backend, fault injection: cut a drone's radio link both ways for DURATION_S "
                        "from START_S after its first setpoint (the start of its flight on the reference); repeatable")
    p.add_argument("--layout", choices=["auto", *(x.value for x in Layout)], default="auto",
                   help="sim backend: sim and controller_container in one process (composed) or two (split); "
                        "auto (default): composed (recorded in-process), split when recording with --group "
                        "(see README: a separate recorder keeps up with the split layout's rate only)")
    return p


def options_from_args(ns: argparse.Namespace) -> FleetOptions:
    """FleetOptions from parsed arguments (raises FleetConfigError)."""
    return FleetOptions(
        backend=Backend(ns.backend), n_drones=ns.drones, field_file=ns.field.resolve(),
        params_file=ns.params.resolve(), fleet_file=ns.fleet_file.resolve(), bag_path=ns.bag, seed=ns.seed,
        solo_controllers=ns.solo_controllers, summary_file=ns.summary, measure_roundtrip=ns.measure_roundtrip,
        exit_on_complete=not ns.no_exit, max_sim_time_s=ns.max_sim_time,
        max_real_time_factor=ns.max_rtf, link_outages=tuple(ns.link_outage),
        group=Group(ns.group),
        layout=auto_layout(ns.bag, Group(ns.group)) if ns.layout == "auto" else Layout(ns.layout),
    )


def main(argv: list[str] | None = None) -> int:
    """Print the process list, or one error line and exit 2."""
    ns = parser().parse_args(argv)
    try:
        opts = options_from_args(ns)
        check_field(opts.field_file)
        procs = build_processes(opts)
    except FleetConfigError as exc:
        print(f"agri fleet: {exc}", file=sys.stderr)
        return 2
    lines = [shlex.join([p.name, p.pkg, p.exe, *p.ros_args]) for p in procs]
    sys.stdout.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
