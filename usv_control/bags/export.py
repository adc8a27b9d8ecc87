"""``usv bag export``: a bag's topics as CSV or Parquet tables, for pandas or MATLAB (no rclpy).

One table per topic, ``<out>/<topic>.csv`` (slashes become ``__``), one row per message:
``log_time_ns``, then every field flattened with dotted names (``pose.pose.position.x``);
fixed arrays such as covariances become one column per element (``pose.covariance.0``).
Sequences of messages (``nav_msgs/Path.poses``, ``DiagnosticArray.status``) go to their own
table ``<topic>.<field>`` with one row per element and the ``message_index`` of their message;
sequences one level deeper (a status's key/values) are one JSON column of that table.
Units and frames are those of the messages (SI, REP-103: ``odom`` ENU, ``base_link`` FLU).
"""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from usv_control.bags.info import BagError, open_bag_file
from usv_control.bags.reader import read_bag

__all__ = ["FORMATS", "export_bag", "flatten_message"]

FORMATS = ("csv", "parquet")


def _is_message(value: Any) -> bool:
    return dataclasses.is_dataclass(value) and not isinstance(value, type)


def flatten_message(msg: Any, prefix: str = "") -> tuple[dict[str, Any], dict[str, list]]:
    """Flatten a rosbags message into scalar columns.

    Returns:
        ``(row, children)``: the scalar columns of this message, and the sequences of nested
        messages by dotted field name (each a list of messages).
    """
    row: dict[str, Any] = {}
    children: dict[str, list] = {}
    for f in dataclasses.fields(msg):
        if f.name == "__msgtype__" or f.name.isupper():  # constants are not data
            continue
        value = getattr(msg, f.name)
        name = f"{prefix}{f.name}"
        if _is_message(value):
            sub, grand = flatten_message(value, name + ".")
            row.update(sub)
            children.update(grand)
        elif isinstance(value, np.ndarray):
            for i, v in enumerate(value.ravel().tolist()):
                row[f"{name}.{i}"] = v
        elif isinstance(value, list | tuple):
            if value and _is_message(value[0]):
                children[name] = list(value)
            else:
                for i, v in enumerate(value):
                    row[f"{name}.{i}"] = v
        else:
            row[name] = value
    return row, children


def _plain(msg: Any) -> dict[str, Any]:
    """A nested message as a JSON-ready dict of its flattened scalar fields."""
    row, children = flatten_message(msg)
    row.update({k: [_plain(m) for m in v] for k, v in children.items()})
    return row


def _table_name(topic: str) -> str:
    return topic.strip("/").replace("/", "__") or "root"


def _write(rows: list[dict[str, Any]], path: Path, fmt: str) -> None:
    columns: list[str] = []
    seen: set[str] = set()
    for r in rows:
        for k in r:
            if k not in seen:
                seen.add(k)
                columns.append(k)
    if fmt == "csv":
        with path.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=columns)
            writer.writeheader()
            writer.writerows(rows)
        return
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.Table.from_pylist(rows, schema=None), path)


def export_bag(bag: str | Path, out_dir: str | Path, fmt: str = "csv",
               topics: list[str] | None = None) -> dict[str, int]:
    """Write one table per topic (and per nested message sequence).

    Args:
        bag: Bag folder or ``.mcap`` file (closed or unfinished).
        out_dir: Output folder (created).
        fmt: ``csv`` or ``parquet``.
        topics: Only these topics (default: all).

    Returns:
        Rows written per table file name.

    Raises:
        BagError: Not a bag, or an unknown format.
    """
    if fmt not in FORMATS:
        raise BagError(f"unknown export format {fmt!r}; one of {', '.join(FORMATS)}")
    if fmt == "parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise BagError("parquet export needs pyarrow (pip install pyarrow)") from None
    folder, _ = open_bag_file(bag)
    data = read_bag(folder, topics=set(topics) if topics else None)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, int] = {}
    for topic, series in sorted(data.items()):
        rows: list[dict[str, Any]] = []
        nested: dict[str, list[dict[str, Any]]] = {}
        for index, (t_ns, msg) in enumerate(series):
            row, children = flatten_message(msg)
            rows.append({"log_time_ns": t_ns, **row})
            for field_name, items in children.items():
                table = nested.setdefault(field_name, [])
                for k, item in enumerate(items):
                    sub, deeper = flatten_message(item)
                    for deep_name, deep_items in deeper.items():  # e.g. KeyValue lists
                        sub[deep_name] = json.dumps([_plain(m) for m in deep_items])
                    table.append({"message_index": index, "log_time_ns": t_ns,
                                  "element_index": k, **sub})
        base = _table_name(topic)
        name = f"{base}.{fmt}"
        _write(rows, out / name, fmt)
        written[name] = len(rows)
        for field_name, table in nested.items():
            name = f"{base}.{field_name}.{fmt}"
            _write(table, out / name, fmt)
            written[name] = len(table)
    return written
