"""Wake the bridge's executor when MAVLink bytes arrive, instead of polling at a fixed rate.

A timer polling the link at 500 Hz cost most of a bridge's CPU: every executor turn
of rclpy (rebuilding its wait set) costs ~0.2-0.5 ms here, so 500 turns a second were
~10-25 % of a core whether or not a packet had come (py-spy of a mavlink-sim bridge:
half of its samples in the executor's wait-set code). :class:`ReadableWaker` runs one
thread that blocks in ``select`` on the link's file descriptor and calls ``wake`` (a
guard condition's ``trigger``) when it is readable; the woken callback reads every
waiting message and calls :meth:`ReadableWaker.consumed`. The thread then waits for
that (``select`` is level-triggered: unread bytes would wake it again at once), so a
burst of packets costs one executor turn, and a packet is read as soon as it comes.

The thread only waits; it never reads the link (pymavlink is used from the executor's
thread alone). ``fd_source`` is asked again on every round, so a reopened link (new
descriptor) is picked up within ``idle_s``; while there is no descriptor (closed,
backing off) the thread sleeps ``idle_s``.
"""

from __future__ import annotations

import select
import threading
from collections.abc import Callable


class ReadableWaker:
    """Calls ``wake()`` whenever ``fd_source()``'s descriptor is readable, once per :meth:`consumed`."""

    def __init__(self, fd_source: Callable[[], int | None], wake: Callable[[], None], idle_s: float = 0.1,
                 consume_timeout_s: float = 0.1) -> None:
        if idle_s <= 0.0 or consume_timeout_s <= 0.0:
            raise ValueError(f"ReadableWaker needs idle_s and consume_timeout_s > 0, got {idle_s}, {consume_timeout_s}")
        self._fd_source = fd_source
        self._wake = wake
        self._idle_s = idle_s
        self._consume_timeout_s = consume_timeout_s
        self._consumed = threading.Event()
        self._stop = threading.Event()
        self.wakes = 0
        """How many times ``wake`` was called."""
        self._thread = threading.Thread(target=self._run, name="mavlink-waker", daemon=True)

    def start(self) -> ReadableWaker:
        """Start the thread; returns self."""
        self._thread.start()
        return self

    def consumed(self) -> None:
        """The woken callback has read what was waiting (call it after each read)."""
        self._consumed.set()

    def stop(self, timeout_s: float = 1.0) -> None:
        """Stop the thread (waits up to ``timeout_s``)."""
        self._stop.set()
        self._consumed.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)

    def _run(self) -> None:
        while not self._stop.is_set():
            fd = self._fd_source()
            if fd is None or fd < 0:
                self._stop.wait(self._idle_s)
                continue
            try:
                readable, _, _ = select.select([fd], [], [], self._idle_s)
            except (OSError, ValueError):  # closed under us (a reopen): ask for the descriptor again
                self._stop.wait(0.01)
                continue
            if not readable or self._stop.is_set():
                continue
            self._consumed.clear()
            self.wakes += 1
            self._wake()
            # level-triggered: wait until the bytes were read (or a while, if the executor is busy)
            self._consumed.wait(self._consume_timeout_s)
