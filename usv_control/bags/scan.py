"""Raw scan of an MCAP file in file order, tolerant of a bag whose writer never closed it.

A bag whose writer was killed has no ``metadata.yaml`` and no MCAP summary/footer; the scan
still yields every message up to the last complete chunk and stops quietly at a truncated
record (:func:`usv_control.bags.recovery.recover_bag` turns such a bag into a closed one).
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NamedTuple

from usv_control.bags.layout import locate_mcap

__all__ = ["RawMessage", "scan_mcap", "scan_records"]


class RawMessage(NamedTuple):
    """One message as stored in an MCAP file.

    Attributes:
        topic: Topic name.
        msgtype: Type name, ``pkg/msg/Name``.
        t_ns: Log time [ns].
        data: CDR bytes.
    """

    topic: str
    msgtype: str
    t_ns: int
    data: bytes


def scan_records(path: str | Path) -> Iterator[Any]:
    """Yield MCAP records of a possibly unfinished file, stopping at the first broken one."""
    from mcap.exceptions import McapError
    from mcap.stream_reader import StreamReader

    with locate_mcap(path)[1].open("rb") as f:
        records = StreamReader(f).records
        while True:
            try:
                record = next(records)
            except (StopIteration, McapError, ValueError, EOFError, struct.error):
                return
            yield record


def scan_mcap(path: str | Path) -> Iterator[RawMessage]:
    """Read the messages of an MCAP file in file order, tolerating a missing end.

    Works on a bag whose writer was killed: yields every message of every complete chunk and
    stops quietly at a truncated record.

    Args:
        path: Bag folder (with one ``.mcap`` file) or the ``.mcap`` file.

    Yields:
        :class:`RawMessage` tuples.
    """
    from mcap.records import Channel, Message, Schema

    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    for record in scan_records(path):
        if isinstance(record, Schema):
            schemas[record.id] = record.name
        elif isinstance(record, Channel):
            channels[record.id] = (record.topic, schemas.get(record.schema_id, ""))
        elif isinstance(record, Message) and record.channel_id in channels:
            topic, msgtype = channels[record.channel_id]
            yield RawMessage(topic, msgtype, record.log_time, bytes(record.data))
