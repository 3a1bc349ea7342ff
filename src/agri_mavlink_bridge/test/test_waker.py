"""ReadableWaker: one wake per burst of bytes, a new descriptor picked up, a clean stop."""

from __future__ import annotations

import socket
import threading
import time

import pytest

from agri_mavlink_bridge.waker import ReadableWaker

pytestmark = pytest.mark.realtime  # real sockets and timeouts: ./agri test runs it alone


def _wait(cond: object, timeout_s: float = 5.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if cond():  # type: ignore[operator]
            return True
        time.sleep(0.005)
    return False


def test_wakes_when_bytes_arrive_and_not_before() -> None:
    a, b = socket.socketpair()
    woken = threading.Event()
    w = ReadableWaker(b.fileno, woken.set, idle_s=0.05).start()
    try:
        assert not woken.wait(0.2), "nothing was sent: no wake"
        a.send(b"x")
        assert woken.wait(2.0)
        assert w.wakes == 1
    finally:
        w.stop()
        a.close()
        b.close()


def test_unread_bytes_wake_once_until_consumed() -> None:
    a, b = socket.socketpair()
    w = ReadableWaker(b.fileno, lambda: None, idle_s=0.05, consume_timeout_s=5.0).start()
    try:
        a.send(b"burst of several packets")
        assert _wait(lambda: w.wakes == 1)
        time.sleep(0.2)
        assert w.wakes == 1, "level-triggered select must not spin while the callback has not read"
        b.recv(100)
        w.consumed()
        a.send(b"next")
        assert _wait(lambda: w.wakes == 2)
    finally:
        w.stop()
        a.close()
        b.close()


def test_follows_a_reopened_descriptor_and_idles_without_one() -> None:
    first_a, first_b = socket.socketpair()
    current: list[socket.socket | None] = [None]
    count = [0]

    def woke() -> None:
        count[0] += 1
        sock = current[0]
        if sock is not None:
            sock.recv(100)
        w.consumed()

    w = ReadableWaker(lambda: current[0].fileno() if current[0] is not None else None, woke, idle_s=0.05).start()
    second_a, second_b = socket.socketpair()
    try:
        time.sleep(0.1)  # no descriptor: nothing happens
        assert count[0] == 0
        current[0] = first_b
        first_a.send(b"1")
        assert _wait(lambda: count[0] == 1)
        current[0] = second_b  # the link was reopened
        second_a.send(b"2")
        assert _wait(lambda: count[0] == 2)
    finally:
        w.stop()
        for s in (first_a, first_b, second_a, second_b):
            s.close()


def test_stop_ends_the_thread_and_bad_arguments_are_refused() -> None:
    w = ReadableWaker(lambda: None, lambda: None, idle_s=0.05).start()
    w.stop()
    assert not w._thread.is_alive()
    with pytest.raises(ValueError, match="idle_s"):
        ReadableWaker(lambda: None, lambda: None, idle_s=0.0)
