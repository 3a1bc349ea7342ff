"""Workspace-wide pytest setup: every test run gets its own ROS 2 domain.

Each pytest process claims a free ROS_DOMAIN_ID (1..100) with an exclusive lock
file, so that parallel runs on the same machine (two developers, CI, a helper)
never see each other's topics, and keeps DDS discovery on localhost. Child
processes that tests start inherit both variables through os.environ.

Hypothesis runs without its per-example deadline (200 ms by default): that is a timed
assert, and on this shared 2-core machine a loaded moment failed a frames property test
with nothing wrong. Performance is measured by the benchmarks, not the tests.
"""

from __future__ import annotations

import fcntl
import os
import random
from pathlib import Path
from typing import IO

from hypothesis import settings

settings.register_profile("agri", deadline=None)
settings.load_profile("agri")

_LOCK_DIR = Path(os.environ.get("AGRI_DOMAIN_LOCK_DIR", "/tmp/agri-ros-domains"))
_held: list[IO[str]] = []


def _claim_domain() -> int:
    _LOCK_DIR.mkdir(parents=True, exist_ok=True)
    candidates = list(range(1, 101))
    random.Random(os.getpid()).shuffle(candidates)
    for domain in candidates:
        handle = (_LOCK_DIR / f"{domain}.lock").open("w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _held.append(handle)
        return domain
    raise RuntimeError(f"no free ROS_DOMAIN_ID in 1..100 (locks in {_LOCK_DIR})")


def pytest_configure() -> None:
    if "AGRI_TEST_DOMAIN_FIXED" not in os.environ:
        os.environ["ROS_DOMAIN_ID"] = str(_claim_domain())
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
