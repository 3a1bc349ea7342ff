"""Signing key files: formats, errors that name the file but not the key, timestamps that persist."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from agri_mavlink_bridge.errors import SigningKeyError
from agri_mavlink_bridge.signing import (
    RESTART_MARGIN_TICKS,
    initial_timestamp,
    key_file_is_private,
    load_key,
    read_saved_timestamp,
    save_timestamp,
    wall_clock_ticks,
)

SECRET = bytes(range(32))


def test_raw_and_hex_keys_load_the_same_secret(tmp_path: Path) -> None:
    raw, hexf = tmp_path / "raw.key", tmp_path / "hex.key"
    raw.write_bytes(SECRET)
    hexf.write_text(SECRET.hex() + "\n")
    assert load_key(raw).secret == SECRET == load_key(hexf).secret


def test_key_is_redacted_in_repr_and_str(tmp_path: Path) -> None:
    f = tmp_path / "k.key"
    f.write_bytes(SECRET)
    key = load_key(f)
    for text in (repr(key), str(key)):
        assert SECRET.hex() not in text
        assert str(SECRET) not in text
        assert "k.key" in text


@pytest.mark.parametrize("content", [b"", b"short", bytes(33), b"zz" * 32])
def test_bad_key_files_name_the_file(tmp_path: Path, content: bytes) -> None:
    f = tmp_path / "bad.key"
    f.write_bytes(content)
    with pytest.raises(SigningKeyError, match=r"bad\.key"):
        load_key(f)


def test_missing_key_file(tmp_path: Path) -> None:
    with pytest.raises(SigningKeyError, match="cannot read"):
        load_key(tmp_path / "absent.key")


def test_timestamp_persists_and_never_goes_back(tmp_path: Path) -> None:
    f = tmp_path / "k.key"
    f.write_bytes(SECRET)
    key = load_key(f)
    now = 1.8e9
    assert initial_timestamp(key, now) == wall_clock_ticks(now)
    future = wall_clock_ticks(now) + 123_456_789
    save_timestamp(key, future)
    assert read_saved_timestamp(key) == future
    # a restart with a clock that went backwards (no RTC) still moves forward
    assert initial_timestamp(key, now - 3600.0) == future + RESTART_MARGIN_TICKS


def test_private_key_file_check(tmp_path: Path) -> None:
    f = tmp_path / "k.key"
    f.write_bytes(SECRET)
    os.chmod(f, 0o600)
    assert key_file_is_private(f)
    os.chmod(f, 0o644)
    assert not key_file_is_private(f)
