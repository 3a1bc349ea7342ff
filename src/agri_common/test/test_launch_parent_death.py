"""NodeProcess children die with the process that started them (PR_SET_PDEATHSIG via setpriv)."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agri_common.launch import die_with_parent_prefix, process_running

pytestmark = pytest.mark.realtime  # wall-clock timing: ./agri test runs it alone, not beside other tests

PARENT = """
import sys, time
from pathlib import Path
from agri_common.launch import NodeProcess
child = NodeProcess(["sleep", "300"], Path(sys.argv[1])).start()
print(child.pid, flush=True)
time.sleep(300)
"""



@pytest.mark.skipif(shutil.which("setpriv") is None, reason="util-linux setpriv not installed")
def test_child_dies_when_its_parent_is_killed(tmp_path: Path) -> None:
    assert die_with_parent_prefix()[:3] == [shutil.which("setpriv"), "--pdeathsig", "TERM"]
    parent = subprocess.Popen([sys.executable, "-c", PARENT, str(tmp_path / "child.log")],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert parent.stdout is not None
        child_pid = int(parent.stdout.readline())
        # setpriv sets the death signal and then execs: wait for the exec (the race is the test's only)
        deadline = time.monotonic() + 20.0
        while Path(f"/proc/{child_pid}/cmdline").read_bytes().split(b"\0")[0] != b"sleep":
            assert time.monotonic() < deadline, "the child never started sleep"
            time.sleep(0.02)
        assert process_running(child_pid)
        parent.send_signal(signal.SIGKILL)  # no chance to clean up: only the kernel can stop the child
        parent.wait(timeout=10)
        deadline = time.monotonic() + 20.0
        while process_running(child_pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not process_running(child_pid), "the child outlived its SIGKILLed parent"
    finally:
        if parent.poll() is None:
            parent.kill()
        if "child_pid" in locals() and process_running(child_pid):
            os.kill(child_pid, signal.SIGKILL)


def test_without_setpriv_nothing_is_prefixed(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert die_with_parent_prefix() == []


def test_process_running_tells_live_from_gone_and_zombie() -> None:
    assert process_running(os.getpid())
    assert not process_running(2**22 + 54321)  # above the kernel's pid_max default
    child = subprocess.Popen(["true"])
    deadline = time.monotonic() + 20.0
    while process_running(child.pid) and time.monotonic() < deadline:  # exits; unreaped it is a zombie
        time.sleep(0.02)
    assert not process_running(child.pid)
    child.wait(timeout=10)
