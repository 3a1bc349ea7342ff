"""A loopback UDP relay that can cut a MAVLink link (tests and benchmarks).

``UdpRelay(vehicle_port)`` listens on its own ``port``; packets from the bridge
go to the vehicle and the vehicle's answers back to the last bridge address.
While ``cut`` is set every packet is dropped both ways, as a radio link that
went silent. It runs in a thread started by :meth:`start` (never in the
constructor) and stops on :meth:`stop`.
"""

from __future__ import annotations

import socket
import threading
import time
from types import TracebackType

LOOPBACK = "127.0.0.1"


class UdpRelay:
    """Relay bridge <-> vehicle over loopback UDP with a cut switch."""

    def __init__(self, vehicle_port: int, host: str = LOOPBACK) -> None:
        self.vehicle = (host, vehicle_port)
        self._from_bridge = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._from_bridge.bind((host, 0))
        self._to_vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._to_vehicle.bind((host, 0))
        self.port = int(self._from_bridge.getsockname()[1])
        self.cut = False
        self.cut_since_s = float("nan")
        self.dropped = 0
        self._peer: tuple[str, int] | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def set_cut(self, cut: bool) -> None:
        """Cut (True) or restore (False) the link; remembers when the cut began (monotonic s)."""
        if cut and not self.cut:
            self.cut_since_s = time.monotonic()
        self.cut = cut

    def start(self) -> UdpRelay:
        """Start relaying in a background thread."""
        for s in (self._from_bridge, self._to_vehicle):
            s.settimeout(0.005)
        self._thread = threading.Thread(target=self._run, name=f"udp-relay-{self.port}", daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.is_set():
            for src in (self._from_bridge, self._to_vehicle):
                try:
                    data, addr = src.recvfrom(65535)
                except (TimeoutError, OSError):
                    continue
                if self.cut:
                    self.dropped += 1
                    continue
                if src is self._from_bridge:
                    self._peer = addr
                    self._to_vehicle.sendto(data, self.vehicle)
                elif self._peer is not None:
                    self._from_bridge.sendto(data, self._peer)

    def stop(self) -> None:
        """Stop the thread and close the sockets."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self._from_bridge.close()
        self._to_vehicle.close()

    def __enter__(self) -> UdpRelay:
        return self.start()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.stop()
