"""Full message definitions (``ros2msg`` text) and RIHS01 type hashes for a bag's schemas.

The recorder stores, per type, the definition text a reader needs to decode the CDR
bytes without the package installed (rosbags, mcap_ros2, Foxglove). Standard types
come from rosbags' ROS 2 Kilted type store; types it lacks (``agri_msgs`` and any
other package on the path) are parsed from the ``.msg`` files installed under
``<prefix>/share/<pkg>/msg/`` of every prefix in ``AMENT_PREFIX_PATH`` (or the
directories given).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from agri_analysis.errors import MessageDefinitionError


def ament_share_dirs(env: dict[str, str] | None = None) -> list[Path]:
    """``<prefix>/share`` for every prefix of ``AMENT_PREFIX_PATH``."""
    text = (os.environ if env is None else env).get("AMENT_PREFIX_PATH", "")
    return [Path(p) / "share" for p in text.split(os.pathsep) if p]


def _msg_files(share_dirs: Iterable[Path]) -> dict[str, Path]:
    found: dict[str, Path] = {}
    for share in share_dirs:
        if not share.is_dir():
            continue
        for path in sorted(share.glob("*/msg/*.msg")):
            name = f"{path.parent.parent.name}/msg/{path.stem}"
            found.setdefault(name, path)
    return found


class MessageDefinitions:
    """Look up ``(definition_text, rihs01_hash)`` of ``pkg/msg/Type`` names."""

    def __init__(self, share_dirs: Iterable[Path] | None = None) -> None:
        self.share_dirs = list(ament_share_dirs() if share_dirs is None else share_dirs)
        self.typestore: Typestore = get_typestore(Stores.ROS2_KILTED)
        missing = {k: v for k, v in _msg_files(self.share_dirs).items() if k not in self.typestore.fielddefs}
        types = {}
        for name, path in missing.items():
            try:
                types.update(get_types_from_msg(path.read_text(encoding="utf-8"), name))
            except Exception as exc:  # rosbags raises its own parser errors
                raise MessageDefinitionError(f"{path}: cannot parse message definition ({exc})") from exc
        self.typestore.register(types)
        self._cache: dict[str, tuple[str, str]] = {}

    def knows(self, msgtype: str) -> bool:
        """True when ``msgtype`` (``pkg/msg/Type``) has a definition."""
        return msgtype in self.typestore.fielddefs

    def get(self, msgtype: str) -> tuple[str, str]:
        """Definition text and RIHS01 hash of ``msgtype``."""
        hit = self._cache.get(msgtype)
        if hit is not None:
            return hit
        if not self.knows(msgtype):
            where = ", ".join(str(p) for p in self.share_dirs) or "no share directories"
            raise MessageDefinitionError(f"no message definition for {msgtype} (looked in {where})")
        text, _ = self.typestore.generate_msgdef(msgtype, ros_version=2)
        out = (text, self.typestore.hash_rihs01(msgtype))
        self._cache[msgtype] = out
        return out
