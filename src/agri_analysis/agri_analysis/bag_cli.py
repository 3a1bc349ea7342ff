"""``./agri bag info|play|repair``: bag tools.

- ``info BAG``: topics, types, message counts, duration.
- ``play BAG [--rate R] [--topics T ...] [--loop]``: republish the serialized
  messages with their recorded timing, ``/clock`` included, with publishers
  created from each topic's recorded QoS (like ``ros2 bag play``).
- ``repair BAG [--out DIR]``: write a readable copy of a bag whose recorder was
  killed (default ``BAG_repaired``); the original is never modified.

Bad input prints one line and exits 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from agri_analysis.bag_io import BagReader
from agri_analysis.bag_repair import repair_bag
from agri_common.errors import AgriError


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line arguments."""
    p = argparse.ArgumentParser(prog="agri bag", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    info = sub.add_parser("info", help="topics, types, counts, duration")
    info.add_argument("bag", type=Path)
    play = sub.add_parser("play", help="republish with the original timing")
    play.add_argument("bag", type=Path)
    play.add_argument("--rate", type=float, default=1.0, help="playback rate factor (> 0)")
    play.add_argument("--topics", nargs="+", default=None, help="only these topics")
    play.add_argument("--loop", action="store_true", help="start again at the end")
    play.add_argument("--delay", type=float, default=1.0, help="wall seconds to wait before the first message")
    rep = sub.add_parser("repair", help="rebuild a readable copy of a killed bag")
    rep.add_argument("bag", type=Path)
    rep.add_argument("--out", type=Path, default=None, help="output bag directory (default BAG_repaired)")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = parse_args(argv)
    try:
        if args.cmd == "info":
            with BagReader(args.bag) as bag:
                print(bag.summary().format())
        elif args.cmd == "repair":
            res = repair_bag(args.bag, args.out)
            state = "source was complete" if res.complete else "source was cut short"
            print(f"repaired {res.source} -> {res.output}: {res.messages} messages on {res.topics} topics "
                  f"({state}; last message at {res.last_log_time_ns / 1e9:.3f} s)")
        else:
            from agri_analysis.bag_player_node import play_bag

            if not args.rate > 0:
                print("agri bag play: --rate must be > 0", file=sys.stderr)
                return 2
            return play_bag(args.bag, args.rate, args.topics, args.loop, args.delay)
    except (AgriError, OSError) as exc:
        print(f"agri bag {args.cmd}: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
