"""Start ROS 2 node executables as separate processes (tests, benchmarks, bring-up).

``node_argv(pkg, exe)`` gives the command ``ros2 run PKG EXE`` would run: the
``ros2`` CLI when it exists, else the installed console script
``install/PKG/lib/PKG/EXE`` of this workspace (the very file ``ros2 run`` starts).
:class:`NodeProcess` runs one with its output in a log file, and stops it with
SIGINT, then SIGTERM, then SIGKILL. On Linux the child also gets SIGTERM when the
process that started it dies (``PR_SET_PDEATHSIG`` through ``setpriv``), so a
killed test or bench leaves no node running (a stalled lockstep sim would
otherwise spin on).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType

WORKSPACE_ROOT = Path(os.environ.get("AGRI_ROOT", Path(__file__).resolve().parents[3]))
PARENT_DEATH_SIGNAL = "TERM"
"""What a child gets when its parent dies (rclpy nodes shut down cleanly on SIGTERM)."""


def die_with_parent_prefix() -> list[str]:
    """``setpriv --pdeathsig TERM --`` (util-linux): run a command so that the kernel sends it
    SIGTERM when the process that started it dies (``PR_SET_PDEATHSIG``, kept across exec).
    Empty where setpriv is missing. A wrapper rather than a ``preexec_fn``: the parents are
    often multi-threaded (DDS), where running Python between fork and exec is unsafe."""
    path = shutil.which("setpriv")
    return [path, "--pdeathsig", PARENT_DEATH_SIGNAL, "--"] if path else []


def process_running(pid: int) -> bool:
    """Process ``pid`` exists and is not a zombie (Linux ``/proc``; a reaped or unknown pid is not running)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text(encoding="ascii", errors="replace")
    except OSError:
        return False
    fields = stat[stat.rfind(")") + 2:].split()
    return bool(fields) and fields[0] != "Z"


def installed_executable(pkg: str, exe: str, root: Path = WORKSPACE_ROOT) -> Path:
    """Path of ``install/PKG/lib/PKG/EXE`` (raises FileNotFoundError when absent)."""
    path = root / "install" / pkg / "lib" / pkg / exe
    if not path.exists():
        raise FileNotFoundError(f"no executable {exe} in package {pkg} ({path}); run ./agri build")
    return path


def node_argv(pkg: str, exe: str, args: Sequence[str] = (), ros_args: Sequence[str] = ()) -> list[str]:
    """Command line that starts node ``exe`` of ``pkg`` (``ros2 run`` when available)."""
    tail = list(args)
    if ros_args:
        tail += ["--ros-args", *ros_args]
    if shutil.which("ros2") and os.environ.get("AGRI_NO_ROS2_CLI") is None:
        return ["ros2", "run", pkg, exe, *tail]
    return [str(installed_executable(pkg, exe)), *tail]


def ros_param_args(params: Mapping[str, object], namespace: str | None = None, name: str | None = None) -> list[str]:
    """``--ros-args`` items for parameters (``-p k:=v``), a namespace and a node name."""
    out: list[str] = []
    if namespace:
        out += ["-r", f"__ns:={namespace}"]
    if name:
        out += ["-r", f"__node:={name}"]
    for key, value in params.items():
        if isinstance(value, bool):
            text = "true" if value else "false"
        elif isinstance(value, list | tuple):
            text = "[" + ",".join(_scalar(v) for v in value) + "]"
        else:
            text = _scalar(value)
        out += ["-p", f"{key}:={text}"]
    return out


def _scalar(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f"'{value}'" if value == "" or any(c in value for c in " ,[]:") else value
    return repr(value)


class NodeProcess:
    """One node (or any command) in its own process group, output to ``log_path``."""

    def __init__(self, argv: Sequence[str], log_path: Path, env: Mapping[str, str] | None = None) -> None:
        self.argv = list(argv)
        self.log_path = Path(log_path)
        self.env = dict(os.environ if env is None else env)
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self) -> NodeProcess:
        """Start the process (no waiting)."""
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        log = self.log_path.open("wb")
        try:
            self.proc = subprocess.Popen(
                [*die_with_parent_prefix(), *self.argv], stdout=log, stderr=subprocess.STDOUT, env=self.env,
                start_new_session=True,
            )
        finally:
            log.close()
        return self

    @property
    def pid(self) -> int:
        """Process id (raises when not started)."""
        if self.proc is None:
            raise RuntimeError("process not started")
        return self.proc.pid

    def poll(self) -> int | None:
        """Exit code, or None while running."""
        return None if self.proc is None else self.proc.poll()

    def wait(self, timeout_s: float) -> int:
        """Wait for exit; raises subprocess.TimeoutExpired."""
        if self.proc is None:
            raise RuntimeError("process not started")
        return self.proc.wait(timeout=timeout_s)

    def send(self, sig: int) -> None:
        """Send a signal to the process group."""
        if self.proc is not None and self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, sig)

    def stop(self, grace_s: float = 5.0) -> int | None:
        """SIGINT, then SIGTERM, then SIGKILL; returns the exit code."""
        if self.proc is None:
            return None
        for sig, wait_s in ((signal.SIGINT, grace_s), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            if self.proc.poll() is not None:
                break
            self.send(sig)
            deadline = time.monotonic() + wait_s
            while self.proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.02)
        return self.proc.poll()

    def output(self) -> str:
        """Everything the process wrote so far."""
        try:
            return self.log_path.read_text(encoding="utf-8", errors="replace")
        except FileNotFoundError:
            return ""

    def __enter__(self) -> NodeProcess:
        return self.start()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.stop()
