"""`./agri demo` and `./agri bench` run on a ROS domain of their own.

They claim an id in 1..100 with the same lock files as conftest.py, so a simulated
run never shares a domain with a test run, another demo, or a real fleet on the
user's domain. Checked here with a private lock directory: the launcher takes only
an id nobody holds, and refuses clearly when none is free.
"""

from __future__ import annotations

import fcntl
import os
import subprocess
from pathlib import Path
from typing import IO

ROOT = Path(__file__).resolve().parents[1]


def _hold(lock_dir: Path, ids: range | list[int]) -> list[IO[str]]:
    held = []
    for d in ids:
        handle = (lock_dir / f"{d}.lock").open("w")
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        held.append(handle)
    return held


def _demo_help(lock_dir: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "AGRI_DOMAIN_ID"}
    env["AGRI_DOMAIN_LOCK_DIR"] = str(lock_dir)
    return subprocess.run([str(ROOT / "agri"), "demo", "--help"], env=env, capture_output=True,
                          text=True, timeout=120, check=False)


def test_takes_the_one_free_domain(tmp_path: Path) -> None:
    held = _hold(tmp_path, [d for d in range(1, 101) if d != 37])
    try:
        proc = _demo_help(tmp_path)
    finally:
        for h in held:
            h.close()
    assert proc.returncode == 0, proc.stderr
    assert "private ROS domain 37 " in proc.stderr


def test_refuses_when_every_domain_is_taken(tmp_path: Path) -> None:
    held = _hold(tmp_path, range(1, 101))
    try:
        proc = _demo_help(tmp_path)
    finally:
        for h in held:
            h.close()
    assert proc.returncode != 0
    assert "no free ROS_DOMAIN_ID in 1..100" in proc.stderr
