"""Shared set-up of the repository-level graph tests: ``tests/fleet_run.py`` (the fleet.sh
runner and the offline replay) is importable as ``fleet_run`` (pytest runs with
``--import-mode=importlib``, which puts no test directory on ``sys.path``)."""

from __future__ import annotations

import sys
from pathlib import Path

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)
