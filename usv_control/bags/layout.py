"""The on-disk layout of a bag folder: its one ``.mcap`` file and its ``metadata.yaml``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from usv_control.bags.errors import BagError

__all__ = ["locate_mcap", "metadata_topics"]


def locate_mcap(path: str | Path) -> tuple[Path, Path]:
    """``(bag_folder, mcap_file)`` of a bag folder or of its ``.mcap`` file.

    Raises:
        BagError: Missing path, or no or several ``.mcap`` files in the folder.
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag (folder or .mcap file)")
    if path.is_file():
        return path.parent, path
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise BagError(f"{path}: no .mcap file in this folder (only MCAP storage is read)")
    if len(files) > 1:
        raise BagError(f"{path}: {len(files)} .mcap files (split bags are not supported)")
    return path, files[0]


def metadata_topics(folder: str | Path) -> dict[str, dict[str, Any]] | None:
    """Per-topic entries of a closed bag's ``metadata.yaml``.

    Returns:
        ``{topic: {"type", "count", "offered_qos_profiles"}}``, or None when the bag has no
        readable ``metadata.yaml`` (an unfinished bag).
    """
    meta = Path(folder) / "metadata.yaml"
    if not meta.exists():
        return None
    try:
        info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
        return {t["topic_metadata"]["name"]: {
                    "type": t["topic_metadata"]["type"], "count": int(t["message_count"]),
                    "offered_qos_profiles": t["topic_metadata"].get("offered_qos_profiles")
                    or ""}
                for t in info["topics_with_message_count"]}
    except (KeyError, TypeError, ValueError, yaml.YAMLError):
        return None
