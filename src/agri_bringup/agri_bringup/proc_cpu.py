"""CPU seconds of running processes over time (Linux ``/proc``), ROS-free.

The fleet bench samples every node's CPU while the fleet runs, so it can split
each node's CPU into the start-up (planning, reference fan-out, discovery) and
the flying part (the lockstep loop): :class:`CpuTimeline` keeps the samples and
:meth:`CpuTimeline.at` reads the cumulative CPU of a process at a given time.
"""

from __future__ import annotations

import bisect
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

CLOCK_TICKS_PER_S = os.sysconf("SC_CLK_TCK")


def process_cpu_s(pid: int) -> float | None:
    """utime + stime of process ``pid`` in seconds (its own threads, not its children); None when gone."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text(encoding="ascii", errors="replace")
    except OSError:
        return None
    fields = stat[stat.rfind(")") + 2:].split()  # after "pid (comm) ": state is fields[0]
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS_PER_S


def read_pid_files(log_dir: Path) -> dict[str, int]:
    """``NAME.pid`` files of a fleet.sh log directory -> {name: pid}."""
    out: dict[str, int] = {}
    for path in sorted(log_dir.glob("*.pid")):
        text = path.read_text(encoding="ascii", errors="replace").strip()
        if text.isdigit():
            out[path.stem] = int(text)
    return out


@dataclass
class CpuTimeline:
    """Samples (monotonic s, cumulative CPU s) per process name."""

    samples: dict[str, list[tuple[float, float]]] = field(default_factory=dict)

    def add(self, name: str, t_s: float, cpu_s: float) -> None:
        """One sample; times of one name must not decrease."""
        rows = self.samples.setdefault(name, [])
        if rows and t_s < rows[-1][0]:
            raise ValueError(f"{name}: sample at {t_s} s is older than the last one ({rows[-1][0]} s)")
        rows.append((t_s, cpu_s))

    def sample_pids(self, pids: dict[str, int], t_s: float | None = None) -> None:
        """Sample every live pid now (``t_s``: time.monotonic() when None)."""
        now = time.monotonic() if t_s is None else t_s
        for name, pid in pids.items():
            cpu = process_cpu_s(pid)
            if cpu is not None:
                self.add(name, now, cpu)

    def at(self, name: str, t_s: float) -> float:
        """Cumulative CPU of ``name`` at ``t_s``: the last sample at or before it (0 before the first)."""
        rows = self.samples.get(name, [])
        i = bisect.bisect_right([r[0] for r in rows], t_s)
        return rows[i - 1][1] if i else 0.0

    def last(self, name: str) -> float:
        """The last sampled CPU of ``name`` (0 when never sampled)."""
        rows = self.samples.get(name, [])
        return rows[-1][1] if rows else 0.0

    def split(self, t_start_s: float, t_end_s: float) -> tuple[dict[str, float], dict[str, float]]:
        """({name: CPU s before t_start_s}, {name: CPU s between t_start_s and t_end_s})."""
        if t_end_s < t_start_s:
            raise ValueError(f"end {t_end_s} s is before start {t_start_s} s")
        before = {n: round(self.at(n, t_start_s), 3) for n in self.samples}
        during = {n: round(self.at(n, t_end_s) - self.at(n, t_start_s), 3) for n in self.samples}
        return before, during
