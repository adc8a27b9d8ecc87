"""Chunk recovery: rewrite a bag whose writer was killed as a normal, closed bag.

Such a bag has no ``metadata.yaml`` and no MCAP summary/footer; every message of every complete
chunk is read back (:mod:`usv_control.bags.scan`) and written into a new bag with
:class:`~usv_control.bags.writer.BagWriter`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from usv_control.bags.errors import UnknownTypeError
from usv_control.bags.scan import scan_records
from usv_control.bags.writer import MAX_CHUNK_SIZE, BagWriter

__all__ = ["recover_bag"]


def recover_bag(
    src: str | Path, dst: str | Path | None = None, *, chunk_size: int = MAX_CHUNK_SIZE
) -> dict[str, int]:
    """Rewrite an unfinished bag (recorder killed) as a normal, closed bag.

    Copies every message of every complete chunk of ``src`` with its topic, type, time, CDR
    bytes, offered QoS profiles and message definition into a new bag.

    Args:
        src: The unfinished bag folder (or its ``.mcap`` file).
        dst: New bag folder (must not exist); default ``<src>_recovered``.
        chunk_size: Chunk size of the new bag [bytes].

    Returns:
        Messages per topic in the new bag.
    """
    from mcap.records import Channel, Message, Schema

    src = Path(src)
    folder = src.parent if src.is_file() else src
    dst = Path(dst) if dst is not None else folder.with_name(folder.name + "_recovered")
    schemas: dict[int, Any] = {}
    channels: dict[int, str] = {}
    with BagWriter(dst, chunk_size=chunk_size, custom_data={"recovered_from": str(folder)}) as w:
        for record in scan_records(src):
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                schema = schemas.get(record.schema_id)
                if schema is None or record.topic in w.topics:
                    continue
                meta = dict(record.metadata)
                rihs01 = meta.get("topic_type_hash") or None
                msgdef = schema.data.decode() if rihs01 and schema.encoding == "ros2msg" else None
                try:
                    w.add_topic(
                        record.topic,
                        schema.name,
                        meta.get("offered_qos_profiles", ""),
                        msgdef=msgdef,
                        rihs01=rihs01 if msgdef else None,
                    )
                except UnknownTypeError:
                    continue
                channels[record.id] = record.topic
            elif isinstance(record, Message) and record.channel_id in channels:
                w.write(channels[record.channel_id], record.log_time, bytes(record.data))
        counts = w.counts
    return counts
