"""The ROS-free rules of the ``usv_foxglove`` live view: what it serves, and how.

* :func:`served_topics` picks, from the graph's ``(name, types)`` list, the topics the server
  offers: those matching the ``topic_whitelist`` regular expression that have one type known
  to ROS 2 Jazzy's standard messages (hidden topics, ``/rosout`` and ``/parameter_events``
  only when the pattern names them).
* :func:`ros2msg_schema` gives the ``ros2msg`` definition Foxglove decodes CDR with (the same
  text a rosbag2 MCAP file carries), so the raw bytes go out unchanged.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence

from usv_control.bags.topics import DEFAULT_EXCLUDED_TOPICS, is_hidden_topic
from usv_control.bags.typestore import jazzy_typestore

__all__ = ["ros2msg_schema", "served_topics"]


def served_topics(discovered: Iterable[tuple[str, Sequence[str]]], whitelist: str,
                  known: Iterable[str] | None = None) -> tuple[dict[str, str], dict[str, str]]:
    """Split the discovered topics into those served and those not (with the reason).

    Args:
        discovered: ``(topic, [types])`` pairs, e.g. ``Node.get_topic_names_and_types()``.
        whitelist: Regular expression a served topic name must match in full.
        known: Type names that can be served (default: the Jazzy typestore's).

    Returns:
        ``({topic: type} served, {topic: reason} refused)``; topics the pattern does not
        match appear in neither.

    Raises:
        ValueError: ``whitelist`` is not a valid regular expression.
    """
    try:
        pattern = re.compile(whitelist)
    except re.error as exc:
        raise ValueError(f"topic_whitelist is not a regular expression: {exc}") from exc
    types = set(jazzy_typestore().fielddefs) if known is None else set(known)
    served: dict[str, str] = {}
    refused: dict[str, str] = {}
    for name, names in discovered:
        if not pattern.fullmatch(name):
            continue
        if (name in DEFAULT_EXCLUDED_TOPICS or is_hidden_topic(name)) and \
                not re.fullmatch(re.escape(name), whitelist):
            continue  # infrastructure topics only when the pattern names them
        if len(names) != 1:
            refused[name] = f"{len(names)} types on one topic ({', '.join(names)})"
        elif names[0] not in types:
            refused[name] = f"type {names[0]} is not a ROS 2 Jazzy standard message"
        else:
            served[name] = names[0]
    return served, refused


def ros2msg_schema(msgtype: str) -> str:
    """The ``ros2msg`` definition of ``msgtype`` with its dependencies (MCAP's schema text).

    Raises:
        KeyError: The type is not in the Jazzy typestore.
    """
    store = jazzy_typestore()
    if msgtype not in store.fielddefs:
        raise KeyError(f"{msgtype} is not a ROS 2 Jazzy standard message")
    text, _ = store.generate_msgdef(msgtype, ros_version=2)
    return text
