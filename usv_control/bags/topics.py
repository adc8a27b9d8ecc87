"""Topic selection of the recorder: which discovered topics a bag records.

ROS-free (no ``rclpy``): the functions work on plain topic and type names, so the rules are
tested without DDS; the ``usv_recorder`` node (``usv_control.nodes.recorder``) feeds them from
the ROS graph.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Sequence

__all__ = ["DEFAULT_EXCLUDED_TOPICS", "is_hidden_topic", "namespaced", "select_topics",
           "topic_wanted"]

#: Topics every node creates; not recorded unless asked for (``include_hidden``).
DEFAULT_EXCLUDED_TOPICS: tuple[str, ...] = ("/rosout", "/parameter_events")


def namespaced(namespace: str, name: str) -> str:
    """The absolute name of the relative topic ``name`` in ``namespace`` (``""``: the root)."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{name}"


def is_hidden_topic(name: str) -> bool:
    """Tell whether a topic is hidden by ROS naming rules (a name token starts with ``_``).

    Args:
        name: Fully qualified topic name, e.g. ``/nav/_action/status``.

    Returns:
        True if any ``/``-separated token of the name starts with an underscore.
    """
    return any(token.startswith("_") for token in name.split("/") if token)


def topic_wanted(name: str, requested: Collection[str] = (), include_hidden: bool = False) -> bool:
    """Decide whether one discovered topic is recorded.

    Args:
        name: Fully qualified topic name.
        requested: Fully qualified names asked for explicitly. When not empty, exactly these
            topics are recorded (hidden or not).
        include_hidden: With an empty ``requested``, also record hidden topics and
            :data:`DEFAULT_EXCLUDED_TOPICS`.

    Returns:
        True if the topic is to be recorded.
    """
    if requested:
        return name in requested
    if include_hidden:
        return True
    return name not in DEFAULT_EXCLUDED_TOPICS and not is_hidden_topic(name)


def select_topics(
    discovered: Iterable[tuple[str, Sequence[str]]],
    requested: Collection[str] = (),
    include_hidden: bool = False,
) -> tuple[dict[str, str], dict[str, str]]:
    """Pick the topics to record from a graph listing.

    Args:
        discovered: ``(topic, [type, ...])`` pairs as ``get_topic_names_and_types`` returns
            them (types as ``pkg/msg/Name``).
        requested: Explicit topic names (see :func:`topic_wanted`).
        include_hidden: See :func:`topic_wanted`.

    Returns:
        ``(selected, rejected)``: ``selected`` maps topic → type for the wanted topics with
        exactly one type; ``rejected`` maps a wanted topic that cannot be recorded to the
        reason (e.g. several types on one name).
    """
    selected: dict[str, str] = {}
    rejected: dict[str, str] = {}
    for name, types in discovered:
        if not topic_wanted(name, requested, include_hidden):
            continue
        unique = sorted(set(types))
        if len(unique) == 1:
            selected[name] = unique[0]
        else:
            rejected[name] = f"topic has {len(unique)} types: {', '.join(unique) or 'none'}"
    return selected, rejected
