"""Repair the ROS 2 Kilted wheels' exported CMake targets inside a venv.

Why: the PyPI wheels were built in a manylinux container, and their exported
CMake target files (``$VIRTUAL_ENV/share/*/cmake/*.cmake``) name that build
host's Python include dir (``/opt/python/cp311-cp311/include/python3.11``) and
its numpy include dir. Those paths do not exist here, so CMake refuses to
configure any package that links a rosidl Python typesupport target (agri_msgs).
This rewrites both to the running interpreter's include dir and numpy's.

Idempotent: a file that no longer names the build host's paths is left alone.
Exit status 0 on success (and prints how many files were rewritten), 2 when the
venv is not where it is said to be.
"""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

BUILD_HOST_PY_INCLUDE = "/opt/python/cp311-cp311/include/python3.11"
BUILD_HOST_NUMPY_INCLUDE = "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include"


def repair(prefix: Path) -> int:
    """Rewrite the build host's include dirs under ``prefix/share``; return files changed."""
    import numpy

    replacements = {
        BUILD_HOST_NUMPY_INCLUDE: numpy.get_include(),
        BUILD_HOST_PY_INCLUDE: sysconfig.get_paths()["include"],
    }
    changed = 0
    for cmake_file in sorted((prefix / "share").glob("*/cmake/*.cmake")):
        text = cmake_file.read_text(encoding="utf-8")
        new = text
        # Longest path first: the numpy dir lives under the Python prefix.
        for old, repl in replacements.items():
            new = new.replace(old, repl)
        if new != text:
            tmp = cmake_file.with_suffix(cmake_file.suffix + ".tmp")
            tmp.write_text(new, encoding="utf-8")
            tmp.replace(cmake_file)
            changed += 1
    return changed


def main(argv: list[str]) -> int:
    prefix = Path(argv[1]) if len(argv) > 1 else Path(sys.prefix)
    if not (prefix / "share").is_dir():
        print(f"repair_wheel_cmake_paths: {prefix}/share is not a directory", file=sys.stderr)
        return 2
    n = repair(prefix)
    print(f"repair_wheel_cmake_paths: rewrote {n} CMake file(s) under {prefix}/share")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
