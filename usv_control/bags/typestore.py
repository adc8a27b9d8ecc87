"""The rosbags typestore of ROS 2 Jazzy's standard messages, built once and shared."""

from __future__ import annotations

from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

__all__ = ["jazzy_typestore"]

_typestore_cache: Typestore | None = None


def jazzy_typestore() -> Typestore:
    """Return the (shared, cached) rosbags typestore of ROS 2 Jazzy's standard messages.

    Returns:
        The ``Stores.ROS2_JAZZY`` typestore.
    """
    global _typestore_cache
    if _typestore_cache is None:
        _typestore_cache = get_typestore(Stores.ROS2_JAZZY)
    return _typestore_cache
