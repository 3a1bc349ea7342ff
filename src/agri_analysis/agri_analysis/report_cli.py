"""``./agri report BAG --out DIR``: the mission report from a recorded bag alone.

Writes report.json, report.md, paths.png, coverage.png and tracking_error.png.
Bad input (not a bag, truncated bag, missing topics, unwritable DIR) prints one
line and exits 2 without writing anything; the bag is only read.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from agri_analysis.errors import BagError, ReportError
from agri_analysis.mission_data import load_mission
from agri_analysis.report import build_report, write_report
from agri_common.coverage import DEFAULT_RESOLUTION_M, DEFAULT_SPRAY_RADIUS_M
from agri_common.errors import AgriError


def check_writable(out_dir: Path) -> None:
    """Raise ReportError unless ``out_dir`` exists (or can be created) and is writable."""
    probe = out_dir
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise ReportError(f"{out_dir}: {probe} is not a directory")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ReportError(f"{out_dir}: directory {probe} is not writable")
    if out_dir.exists():
        try:
            with tempfile.TemporaryFile(dir=out_dir):
                pass
        except OSError as exc:
            raise ReportError(f"{out_dir}: cannot write there ({exc.strerror})") from exc


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line arguments."""
    p = argparse.ArgumentParser(prog="agri report", description=__doc__.splitlines()[0])
    p.add_argument("bag", type=Path, help="rosbag2 bag directory (MCAP)")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--spray-radius-m", type=float, default=DEFAULT_SPRAY_RADIUS_M, help="spray disc radius (m)")
    p.add_argument("--resolution-m", type=float, default=DEFAULT_RESOLUTION_M, help="coverage raster cell (m)")
    p.add_argument("--no-progress", action="store_true", help="never show a progress bar")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = parse_args(argv)
    try:
        if not args.spray_radius_m > 0 or not args.resolution_m > 0:
            raise ReportError("--spray-radius-m and --resolution-m must be > 0")
        check_writable(args.out)
        mission = load_mission(args.bag, progress=False if args.no_progress else None)
        data = build_report(mission, args.spray_radius_m, args.resolution_m)
        paths = write_report(data, args.out)
    except (AgriError, BagError, OSError) as exc:
        print(f"agri report: {exc}", file=sys.stderr)
        return 2
    r = data.report
    print(
        f"max tracking error {r.max_tracking_error_m:.3f} m, over-spray {r.over_spray_m2:.1f} m² "
        f"({r.over_spray_pct:.2f} %), under-spray {r.under_spray_m2:.1f} m² ({r.under_spray_pct:.2f} %), "
        f"operation {r.operation_time_s:.1f} s, keep-out entries {r.keepout_entries}, "
        f"min separation {r.min_separation_m:.2f} m"
    )
    for note in r.notes:
        print(f"agri report: note: {note}", file=sys.stderr)
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
