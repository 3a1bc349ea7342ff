"""``./agri plan FIELD --out PLAN.json``: plan the leader trajectory offline.

Writes the plan file (:mod:`agri_planner.plan_io`) and a PNG of the field, obstacles,
keep-outs and path (``--png``, default PLAN.png beside the JSON). On bad input it
prints one line naming the file and the problem, exits 2 and writes nothing.
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from agri_common.errors import AgriError
from agri_common.field import load_field
from agri_planner.apf import ApfConfig
from agri_planner.planner import Method, PlannerConfig, plan_leader
from agri_planner.route import RouteConfig
from agri_planner.timelaw import TimeLawConfig

EXIT_BAD_INPUT = 2


def build_parser() -> argparse.ArgumentParser:
    """The command line (defaults are the paper scenario's)."""
    d_route, d_law = RouteConfig(), TimeLawConfig()
    p = argparse.ArgumentParser(prog="agri plan", description=__doc__.splitlines()[0])
    p.add_argument("field", type=Path, help="field file: .yaml (local ENU m) or .geojson (WGS84)")
    p.add_argument("--out", type=Path, required=True, help="plan JSON to write")
    p.add_argument("--png", type=Path, default=None, help="PNG to write (default: OUT with .png)")
    p.add_argument("--method", default=Method.APF.value, choices=[m.value for m in Method])
    p.add_argument("--n-drones", type=int, default=d_route.n_drones)
    p.add_argument("--spray-radius", type=float, default=d_route.spray_radius_m, help="m")
    p.add_argument("--pass-angle-deg", type=float, default=None, help="pass direction (default: fewest turns)")
    p.add_argument("--turn-margin", type=float, default=d_route.turn_margin_m, help="m outside the field")
    p.add_argument("--speed", type=float, default=d_law.speed_mps, help="cruise speed, m/s")
    p.add_argument("--accel", type=float, default=d_law.accel_mps2, help="acceleration limit, m/s^2")
    p.add_argument("--altitude", type=float, default=d_law.altitude_m, help="m")
    p.add_argument("--mu", type=float, default=ApfConfig().mu, help="loop-force scale")
    return p


def config_from_args(args: argparse.Namespace) -> PlannerConfig:
    """PlannerConfig from parsed arguments (raises PlannerConfigError)."""
    angle = None if args.pass_angle_deg is None else math.radians(args.pass_angle_deg)
    return PlannerConfig(
        route=RouteConfig(n_drones=args.n_drones, spray_radius_m=args.spray_radius, pass_angle_rad=angle,
                          turn_margin_m=args.turn_margin),
        apf=ApfConfig(mu=args.mu),
        time_law=TimeLawConfig(speed_mps=args.speed, accel_mps2=args.accel, altitude_m=args.altitude),
        method=Method.parse(args.method),
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    args = build_parser().parse_args(argv)
    png = args.png if args.png is not None else args.out.with_suffix(".png")
    from agri_planner.plan_io import plan_to_json
    from agri_planner.plot import plot_plan

    with tempfile.TemporaryDirectory(prefix="agri-plan-") as tmpdir:
        try:
            cfg = config_from_args(args)
            fld = load_field(args.field)
            plan = plan_leader(fld, cfg, plan_id=1)
            tmp_json = Path(tmpdir) / "plan.json"
            tmp_png = Path(tmpdir) / "plan.png"
            tmp_json.write_text(plan_to_json(fld, plan), encoding="utf-8")
            plot_plan(fld, plan, tmp_png, cfg.route.turn_margin_m)
        except AgriError as exc:
            print(f"agri plan: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except OSError as exc:  # the plot could not be drawn or saved
            print(f"agri plan: cannot write the plot: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        moved: list[Path] = []
        try:
            for final, tmp in ((png, tmp_png), (args.out, tmp_json)):  # the plan last: it is what counts
                final.parent.mkdir(parents=True, exist_ok=True)
                shutil.move(tmp, final)
                moved.append(final)
        except OSError as exc:
            for done in moved:  # nothing partial: no plot without its plan
                done.unlink(missing_ok=True)
            print(f"agri plan: cannot write {exc.filename}: {exc.strerror}", file=sys.stderr)
            return EXIT_BAD_INPUT
    print(
        f"{fld.name}: {plan.method.value}, {plan.route.n_passes} passes, {plan.path_length_m:.1f} m, "
        f"{plan.trajectory.duration_s:.1f} s, {plan.keepout_entries} keep-out entries, "
        f"planned in {plan.planning_time_s * 1e3:.1f} ms -> {args.out}, {png}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
