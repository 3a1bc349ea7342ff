"""MAVLink 2 signing: the 32-byte secret key from a file and a persisted timestamp.

The key file holds either the 32 raw bytes or 64 hexadecimal characters (optional
surrounding whitespace). The key object never prints the key (its repr is
redacted) and errors name the file, never its content.

Signing timestamps count 10 us units since 2015-01-01 00:00 UTC. A receiver
rejects a stream whose timestamp goes backwards, so the last timestamp used is
written to ``<key_file>.timestamp`` and a restart starts from
max(saved + margin, wall clock): links keep working after a restart even when
the clock of the companion computer is wrong (no RTC).
"""

from __future__ import annotations

import os
import stat
import string
from dataclasses import dataclass, field
from pathlib import Path

from agri_mavlink_bridge.errors import SigningKeyError

KEY_LENGTH_BYTES = 32
EPOCH_2015_UNIX_S = 1_420_070_400
TICKS_PER_S = 100_000
RESTART_MARGIN_TICKS = 10 * TICKS_PER_S
"""Added to a saved timestamp on restart: covers packets signed after the last save (10 s)."""


@dataclass(frozen=True)
class SigningKey:
    """A 32-byte secret key and the file it came from (repr and str are redacted)."""

    secret: bytes = field(repr=False)
    path: Path

    def __post_init__(self) -> None:
        if len(self.secret) != KEY_LENGTH_BYTES:
            raise SigningKeyError(f"signing key {self.path}: must be {KEY_LENGTH_BYTES} bytes")

    def __str__(self) -> str:
        return f"SigningKey({self.path}, <redacted>)"

    @property
    def timestamp_path(self) -> Path:
        """Where the signing timestamp persists across restarts."""
        return self.path.with_name(self.path.name + ".timestamp")


def load_key(path: str | Path) -> SigningKey:
    """Read a signing key file (raw 32 bytes or 64 hex characters)."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise SigningKeyError(f"signing key {p}: cannot read ({exc.strerror or exc})") from None
    if len(data) == KEY_LENGTH_BYTES:
        return SigningKey(data, p)
    text = data.strip()
    if len(text) == 2 * KEY_LENGTH_BYTES and all(chr(c) in string.hexdigits for c in text):
        return SigningKey(bytes.fromhex(text.decode("ascii")), p)
    raise SigningKeyError(
        f"signing key {p}: expected {KEY_LENGTH_BYTES} raw bytes or {2 * KEY_LENGTH_BYTES} hex characters, "
        f"got {len(data)} bytes"
    )


def key_file_is_private(path: str | Path) -> bool:
    """True when no group or other permission bits are set on the key file."""
    mode = os.stat(path).st_mode
    return not mode & (stat.S_IRWXG | stat.S_IRWXO)


def wall_clock_ticks(unix_time_s: float) -> int:
    """Signing timestamp (10 us ticks since 2015) of a Unix time."""
    return int(max(unix_time_s - EPOCH_2015_UNIX_S, 0.0) * TICKS_PER_S)


def read_saved_timestamp(key: SigningKey) -> int:
    """Last persisted timestamp (0 when none or unreadable)."""
    try:
        return int(key.timestamp_path.read_text(encoding="ascii").strip())
    except (OSError, ValueError):
        return 0


def initial_timestamp(key: SigningKey, unix_time_s: float) -> int:
    """Timestamp to start signing with: never below a saved one (plus margin)."""
    saved = read_saved_timestamp(key)
    start = wall_clock_ticks(unix_time_s)
    return max(start, saved + RESTART_MARGIN_TICKS) if saved else start


def save_timestamp(key: SigningKey, timestamp: int) -> None:
    """Persist ``timestamp`` atomically (write a temporary file, then rename)."""
    tmp = key.timestamp_path.with_name(key.timestamp_path.name + ".tmp")
    tmp.write_text(f"{int(timestamp)}\n", encoding="ascii")
    os.replace(tmp, key.timestamp_path)
