"""``usv bag info``: what a rosbag2/MCAP bag holds, with rates, gaps and drop hints (no rclpy).

Works on closed bags and on bags whose recorder was killed (read up to the last complete
chunk). Rates and gaps come from the log times; for messages that start with a
``std_msgs/Header`` the header stamps are read too (straight from the CDR bytes: the stamp is
the first field), and a stamp step much larger than the typical one is reported as messages
probably dropped.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from usv_control.bags.errors import BagError
from usv_control.bags.layout import locate_mcap, metadata_topics
from usv_control.bags.scan import scan_mcap
from usv_control.bags.typestore import jazzy_typestore

__all__ = ["BagError", "BagSummary", "TopicStats", "format_summary", "is_closed",
           "open_bag_file", "summarize_bag"]

MCAP_MAGIC = b"\x89MCAP0\r\n"
#: A log-time step larger than this many typical steps is a gap (reception jitters).
GAP_FACTOR = 3.0
#: A header-stamp step larger than this many typical steps means missing messages (stamps of
#: a periodic stream are regular: one missing message doubles the step).
STAMP_GAP_FACTOR = 1.5


@dataclass
class TopicStats:
    """Statistics of one topic.

    Attributes:
        topic: Topic name.
        msgtype: Message type, ``pkg/msg/Name``.
        count: Messages in the bag.
        first_s: First log time relative to the bag start [s].
        last_s: Last log time relative to the bag start [s].
        rate_hz: Mean rate over the topic's own span [Hz] (None with fewer than 2 messages).
        gaps: Log-time steps longer than ``GAP_FACTOR`` typical steps.
        max_gap_s: Longest log-time step [s].
        stamped: The type starts with a ``std_msgs/Header``.
        stamp_gaps: Header-stamp steps longer than ``GAP_FACTOR`` typical steps.
        missing_estimate: Messages probably missing, from the stamp gaps.
        metadata_count: Count written in ``metadata.yaml`` (None if no metadata).
    """

    topic: str
    msgtype: str
    count: int
    first_s: float
    last_s: float
    rate_hz: float | None
    gaps: int
    max_gap_s: float
    stamped: bool
    stamp_gaps: int = 0
    missing_estimate: int = 0
    metadata_count: int | None = None


@dataclass
class BagSummary:
    """What :func:`summarize_bag` found."""

    path: Path
    mcap_file: Path
    size_bytes: int
    closed: bool
    start_ns: int
    end_ns: int
    messages: int
    topics: list[TopicStats] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        """Span of the log times [s]."""
        return (self.end_ns - self.start_ns) * 1e-9


def open_bag_file(path: str | Path) -> tuple[Path, Path]:
    """Locate a bag's MCAP file and check that it is one.

    Returns:
        ``(bag_folder, mcap_file)``.

    Raises:
        BagError: Missing path, no or several ``.mcap`` files, or not an MCAP file.
    """
    folder, mcap = locate_mcap(path)
    with mcap.open("rb") as f:
        head = f.read(len(MCAP_MAGIC))
    if head != MCAP_MAGIC:
        raise BagError(f"{mcap}: not an MCAP file (wrong magic bytes)")
    return folder, mcap


def is_closed(mcap: Path) -> bool:
    """True when the MCAP file ends with its closing magic (the writer finished it)."""
    size = mcap.stat().st_size
    if size < 2 * len(MCAP_MAGIC):
        return False
    with mcap.open("rb") as f:
        f.seek(size - len(MCAP_MAGIC))
        return f.read() == MCAP_MAGIC


def _steps(values_ns: np.ndarray, factor: float = GAP_FACTOR) -> tuple[int, float, float]:
    """``(gaps, max_step_s, typical_step_s)`` of a sorted time series."""
    if values_ns.size < 2:
        return 0, 0.0, 0.0
    steps = np.diff(values_ns) * 1e-9
    typical = float(np.median(steps))
    limit = factor * typical if typical > 0 else np.inf
    return int(np.count_nonzero(steps > limit)), float(steps.max()), typical


def _header_stamps(datas: Sequence[bytes]) -> np.ndarray:
    """Header stamps [ns] read from CDR bytes (4-byte encapsulation, then int32 sec, uint32 ns)."""
    out = np.empty(len(datas), dtype=np.int64)
    for i, d in enumerate(datas):
        little = d[1] == 1
        sec, nsec = struct.unpack_from("<iI" if little else ">iI", d, 4)
        out[i] = sec * 1_000_000_000 + nsec
    return out


def _starts_with_header(msgtype: str) -> bool:
    store = jazzy_typestore()
    try:
        fields = store.fielddefs[msgtype][1]
    except KeyError:
        return False
    if not fields:
        return False
    _, (kind, detail) = fields[0]
    return getattr(kind, "name", str(kind)) == "NAME" and detail == "std_msgs/msg/Header"


def summarize_bag(path: str | Path) -> BagSummary:
    """Read a whole bag and summarise it.

    Raises:
        BagError: Not a readable MCAP bag, or no message in it.
    """
    folder, mcap = open_bag_file(path)
    closed = is_closed(mcap)
    per_topic: dict[str, tuple[str, list[int], list[bytes]]] = {}
    for m in scan_mcap(mcap):
        entry = per_topic.setdefault(m.topic, (m.msgtype, [], []))
        entry[1].append(m.t_ns)
        entry[2].append(m.data)
    notes = []
    if not closed:
        notes.append("the bag is unfinished (recorder killed?): read up to its last complete "
                     f"chunk; `usv bag recover {folder}` rewrites it as a closed bag")
    if not per_topic:
        raise BagError(f"{mcap}: no readable message (empty or truncated before the first "
                       "complete chunk)")
    start = min(min(t) for _, t, _ in per_topic.values())
    end = max(max(t) for _, t, _ in per_topic.values())
    topics_meta = metadata_topics(folder)
    counts = None if topics_meta is None else {t: m["count"] for t, m in topics_meta.items()}
    stats = []
    for topic in sorted(per_topic):
        msgtype, times, datas = per_topic[topic]
        t = np.sort(np.asarray(times, dtype=np.int64))
        gaps, max_gap, _ = _steps(t)
        span = (t[-1] - t[0]) * 1e-9
        rate = (t.size - 1) / span if t.size > 1 and span > 0 else None
        s = TopicStats(topic, msgtype, int(t.size), (t[0] - start) * 1e-9,
                       (t[-1] - start) * 1e-9, rate, gaps, max_gap,
                       _starts_with_header(msgtype))
        if s.stamped and t.size > 2:
            try:
                stamps = np.unique(_header_stamps(datas))
            except (struct.error, IndexError):
                stamps = np.empty(0, dtype=np.int64)
            sgaps, _, typical = _steps(stamps, STAMP_GAP_FACTOR)
            s.stamp_gaps = sgaps
            if sgaps and typical > 0:
                steps = np.diff(stamps) * 1e-9
                big = steps[steps > STAMP_GAP_FACTOR * typical]
                s.missing_estimate = int(np.sum(np.round(big / typical) - 1))
        if counts is not None:
            s.metadata_count = counts.get(topic)
            if s.metadata_count is not None and s.metadata_count != s.count:
                notes.append(f"{topic}: metadata.yaml says {s.metadata_count} messages, the "
                             f"file holds {s.count}")
        if s.missing_estimate:
            notes.append(f"{topic}: {s.stamp_gaps} gaps in the header stamps, about "
                         f"{s.missing_estimate} messages probably dropped")
        stats.append(s)
    return BagSummary(folder, mcap, mcap.stat().st_size, closed, start, end,
                      sum(s.count for s in stats), stats, notes)


def format_summary(s: BagSummary) -> str:
    """The text ``usv bag info`` prints."""
    lines = [
        f"bag:        {s.path}",
        f"file:       {s.mcap_file.name} ({s.size_bytes / 1e6:.2f} MB, MCAP, "
        f"{'closed' if s.closed else 'NOT closed'})",
        f"duration:   {s.duration_s:.3f} s (log time {s.start_ns * 1e-9:.3f} to "
        f"{s.end_ns * 1e-9:.3f} s)",
        f"messages:   {s.messages} on {len(s.topics)} topics",
        "",
    ]
    width = max(len(t.topic) for t in s.topics)
    twidth = max(len(t.msgtype) for t in s.topics)
    lines.append(f"{'topic':<{width}}  {'type':<{twidth}}  {'count':>7}  {'rate Hz':>8}  "
                 f"{'max gap s':>9}  {'gaps':>4}  stamp gaps")
    for t in s.topics:
        rate = "-" if t.rate_hz is None else f"{t.rate_hz:.1f}"
        stamp = (f"{t.stamp_gaps} (~{t.missing_estimate} missing)" if t.stamp_gaps
                 else ("0" if t.stamped else "-"))
        lines.append(f"{t.topic:<{width}}  {t.msgtype:<{twidth}}  {t.count:>7}  {rate:>8}  "
                     f"{t.max_gap_s:>9.3f}  {t.gaps:>4}  {stamp}")
    if s.notes:
        lines.append("")
        lines += [f"note: {n}" for n in s.notes]
    return "\n".join(lines)
