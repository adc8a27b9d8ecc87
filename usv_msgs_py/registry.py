"""Message classes by ROS type name (``pkg/msg/Name``), for generic tools (recorder, replay)."""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["message_class"]


def message_class(msgtype: str) -> Any:
    """The Python class of a ROS message type named ``pkg/msg/Name``.

    Raises:
        ValueError: If ``msgtype`` is not of the form ``pkg/msg/Name``.
        ImportError, AttributeError: If the package or the message is not installed.
    """
    parts = msgtype.split("/")
    if len(parts) != 3:
        raise ValueError(f"{msgtype!r}: expected a message type 'pkg/msg/Name'")
    pkg, sub, name = parts
    return getattr(importlib.import_module(f"{pkg}.{sub}"), name)
