"""Reading a whole bag into memory, closed (rosbags' ``AnyReader``) or unfinished (raw scan)."""

from __future__ import annotations

from collections.abc import Collection
from pathlib import Path
from typing import Any

from usv_control.bags.scan import scan_mcap
from usv_control.bags.typestore import jazzy_typestore

__all__ = ["read_bag"]


def read_bag(
    path: str | Path, *, raw: bool = False, topics: Collection[str] | None = None
) -> dict[str, list[tuple[int, Any]]]:
    """Read a bag into memory, topic by topic.

    A closed bag (with ``metadata.yaml``) is read with rosbags' ``AnyReader``; an unfinished
    one (recorder killed) with :func:`scan_mcap`.

    Args:
        path: Bag folder.
        raw: Return the CDR bytes instead of deserialised messages.
        topics: Only these topics (default: all).

    Returns:
        ``{topic: [(t_ns, message), ...]}`` in time order; messages are rosbags dataclasses
        (fields as in ROS, arrays as numpy arrays), or ``bytes`` with ``raw=True``. Topics
        without messages map to an empty list.
    """
    path = Path(path)
    out: dict[str, list[tuple[int, Any]]] = {}
    if (path / "metadata.yaml").exists():
        from rosbags.highlevel import AnyReader

        with AnyReader([path], default_typestore=jazzy_typestore()) as reader:
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            for c in conns:
                out.setdefault(c.topic, [])
            if not conns:  # (rosbags reads every connection when given none)
                return out
            for conn, t_ns, data in reader.messages(connections=conns):
                msg = bytes(data) if raw else reader.deserialize(data, conn.msgtype)
                out[conn.topic].append((t_ns, msg))
        return out
    store = jazzy_typestore()
    for m in scan_mcap(path):
        if topics is not None and m.topic not in topics:
            continue
        msg = m.data if raw else store.deserialize_cdr(m.data, m.msgtype)
        out.setdefault(m.topic, []).append((m.t_ns, msg))
    for series in out.values():
        series.sort(key=lambda item: item[0])
    return out
