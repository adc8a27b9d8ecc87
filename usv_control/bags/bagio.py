"""ROS-free part of the recorder: topic selection, QoS matching and rosbag2/MCAP bag I/O.

Nothing here imports ``rclpy``: every function works on plain data (topic names, type
names, rosbags :class:`~rosbags.interfaces.Qos` tuples, CDR bytes) so it can be tested and
used for analysis without DDS. The ``usv_recorder`` node (``usv_control.nodes.recorder``) is a
thin layer that feeds it from the ROS graph.

Bags are rosbag2 bags (``metadata.yaml`` + one ``<name>.mcap`` file, metadata version 9, the
format of ROS 2 Jazzy), written with rosbags' :class:`~rosbags.rosbag2.Writer`. Two things are
added on top of the stock MCAP storage writer:

* a configurable chunk size and :meth:`BagWriter.flush`, which closes the pending chunk and
  hands it to the operating system, so a recorder killed with SIGKILL loses at most the
  messages received since the last flush;
* the per-channel ``topic_type_hash`` metadata that rosbag2 Jazzy writes beside
  ``offered_qos_profiles``.

A bag whose writer never closed it (no ``metadata.yaml``, no MCAP summary/footer) is still
read by :func:`read_bag` and :func:`scan_mcap` (every message up to the last complete chunk),
and :func:`recover_bag` turns it into a normal closed bag.
"""

from __future__ import annotations

import struct
from collections.abc import Collection, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, NamedTuple

import yaml
from rosbags.interfaces import (
    Connection,
    ConnectionExtRosbag2,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import Channel as _McapChannel
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.rosbag2.storage_mcap import write_channel as _write_channel
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "DEFAULT_EXCLUDED_TOPICS",
    "MAX_CHUNK_SIZE",
    "MIN_CHUNK_SIZE",
    "BagError",
    "BagWriter",
    "RawMessage",
    "SubscriptionQos",
    "UnknownTypeError",
    "choose_subscription_qos",
    "incompatible_offers",
    "is_hidden_topic",
    "jazzy_typestore",
    "locate_mcap",
    "metadata_topics",
    "qos_from_yaml",
    "qos_to_yaml",
    "read_bag",
    "recover_bag",
    "scan_mcap",
    "select_topics",
    "topic_wanted",
]

#: Topics every node creates; not recorded unless asked for (``include_hidden``).
DEFAULT_EXCLUDED_TOPICS: tuple[str, ...] = ("/rosout", "/parameter_events")

#: Default uncompressed chunk size [bytes]: ~0.35 s of a 1 kHz Odometry stream.
DEFAULT_CHUNK_SIZE = 256 * 1024
#: Smallest accepted chunk size [bytes].
MIN_CHUNK_SIZE = 4 * 1024
#: Largest accepted chunk size [bytes] (rosbags' own, fixed, chunk size).
MAX_CHUNK_SIZE = 1024 * 1024

#: ``rmw`` "infinite" duration (``RMW_DURATION_INFINITE``) as rosbag2 writes it.
_INFINITE = QosTime(9223372036, 854775807)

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


# --------------------------------------------------------------------------- topic selection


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


# ----------------------------------------------------------------------------------- QoS


@dataclass(frozen=True)
class SubscriptionQos:
    """QoS a recorder subscription requests (keep-last history).

    Attributes:
        reliability: ``RELIABLE`` or ``BEST_EFFORT``.
        durability: ``TRANSIENT_LOCAL`` or ``VOLATILE``.
        depth: Keep-last depth of the subscription's queue.
        notes: Human-readable remarks on mixed offers (empty when the offers agree).
    """

    reliability: QosReliability
    durability: QosDurability
    depth: int
    notes: tuple[str, ...] = ()


def choose_subscription_qos(offers: Sequence[Qos], depth: int = 1000) -> SubscriptionQos:
    """Choose the subscription QoS that matches every offering publisher.

    The rule is rosbag2's (``Rosbag2QoS::adapt_request_to_offers``): reliable only if every
    publisher is reliable (a reliable request does not match a best-effort offer), transient
    local only if every publisher is transient local (a transient-local request does not match
    a volatile offer). The depth is at least ``depth`` and at least the deepest offer, so the
    recorder's queue absorbs bursts.

    Args:
        offers: QoS profiles of the publishers on the topic.
        depth: Minimum keep-last depth.

    Returns:
        The QoS to request. With no offers: reliable, volatile.
    """
    if depth < 1:
        raise ValueError(f"depth must be >= 1, got {depth}")
    notes: list[str] = []
    n_reliable = sum(q.reliability == QosReliability.RELIABLE for q in offers)
    n_latched = sum(q.durability == QosDurability.TRANSIENT_LOCAL for q in offers)
    if n_reliable == len(offers):
        reliability = QosReliability.RELIABLE
    else:
        reliability = QosReliability.BEST_EFFORT
        if n_reliable:
            notes.append(
                f"{n_reliable} of {len(offers)} publishers are reliable: subscribing best "
                "effort, messages of the reliable ones may be dropped"
            )
    if offers and n_latched == len(offers):
        durability = QosDurability.TRANSIENT_LOCAL
    else:
        durability = QosDurability.VOLATILE
        if n_latched:
            notes.append(
                f"{n_latched} of {len(offers)} publishers are transient local: subscribing "
                "volatile, messages published before the recorder joined are not recorded"
            )
    deepest = max((q.depth for q in offers if q.history == QosHistory.KEEP_LAST), default=0)
    return SubscriptionQos(reliability, durability, max(depth, deepest), tuple(notes))


def incompatible_offers(current: SubscriptionQos, offers: Sequence[Qos]) -> list[Qos]:
    """List the offers that an existing subscription does not match.

    Args:
        current: QoS of the existing subscription.
        offers: QoS profiles of the publishers now on the topic.

    Returns:
        The offers that cannot reach the subscription (reliable request vs. a non-reliable
        offer, transient-local request vs. a non-transient-local offer).
    """
    bad = []
    for q in offers:
        if (
            current.reliability == QosReliability.RELIABLE
            and q.reliability != QosReliability.RELIABLE
        ) or (
            current.durability == QosDurability.TRANSIENT_LOCAL
            and q.durability != QosDurability.TRANSIENT_LOCAL
        ):
            bad.append(q)
    return bad


def _time_dict(t: QosTime) -> dict[str, int]:
    return {"sec": int(t.sec), "nsec": int(t.nsec)}


def qos_to_yaml(profiles: Sequence[Qos]) -> str:
    """Serialise QoS profiles the way rosbag2 Jazzy does (metadata version 9).

    A YAML sequence of mappings with lower-case policy names (``keep_last``, ``reliable``,
    ``transient_local``, ``automatic``) and durations as ``{sec, nsec}``; the string stored in
    the MCAP channel metadata ``offered_qos_profiles`` and (as a list) in ``metadata.yaml``.

    Args:
        profiles: QoS profiles.

    Returns:
        The YAML text (empty string for no profiles, as rosbag2 writes it).
    """
    if not profiles:
        return ""
    items = [
        {
            "history": q.history.name.lower(),
            "depth": int(q.depth),
            "reliability": q.reliability.name.lower(),
            "durability": q.durability.name.lower(),
            "deadline": _time_dict(q.deadline),
            "lifespan": _time_dict(q.lifespan),
            "liveliness": q.liveliness.name.lower(),
            "liveliness_lease_duration": _time_dict(q.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(q.avoid_ros_namespace_conventions),
        }
        for q in profiles
    ]
    return yaml.safe_dump(items, sort_keys=False, default_flow_style=False)


def _policy(enum: Any, value: Any, default: Any) -> Any:
    if isinstance(value, int) and not isinstance(value, bool):
        try:
            return enum(value)
        except ValueError:
            return default
    if isinstance(value, str):
        return enum.__members__.get(value.upper(), default)
    return default


def _time(value: Any) -> QosTime:
    if isinstance(value, Mapping):
        return QosTime(int(value.get("sec", 0)), int(value.get("nsec", 0)))
    return QosTime(0, 0)


def qos_from_yaml(text: str) -> list[Qos]:
    """Parse ``offered_qos_profiles`` YAML of rosbag2 metadata version 9 (names) or 8 (ints).

    Args:
        text: The YAML text (may be empty).

    Returns:
        The profiles; unknown policy values become ``UNKNOWN``.

    Raises:
        ValueError: The text is not a YAML sequence of mappings.
    """
    if not text or not text.strip():
        return []
    items = yaml.safe_load(text)
    if items is None:
        return []
    if not isinstance(items, list) or not all(isinstance(x, Mapping) for x in items):
        raise ValueError("offered_qos_profiles must be a YAML sequence of mappings")
    return [
        Qos(
            history=_policy(QosHistory, x.get("history"), QosHistory.UNKNOWN),
            depth=int(x.get("depth", 0)),
            reliability=_policy(QosReliability, x.get("reliability"), QosReliability.UNKNOWN),
            durability=_policy(QosDurability, x.get("durability"), QosDurability.UNKNOWN),
            deadline=_time(x.get("deadline")),
            lifespan=_time(x.get("lifespan")),
            liveliness=_policy(QosLiveliness, x.get("liveliness"), QosLiveliness.UNKNOWN),
            liveliness_lease_duration=_time(x.get("liveliness_lease_duration")),
            avoid_ros_namespace_conventions=bool(x.get("avoid_ros_namespace_conventions", False)),
        )
        for x in items
    ]


# ---------------------------------------------------------------------------- bag writing


class UnknownTypeError(KeyError):
    """A message type is not in the typestore and no definition was given."""


def _mcap_string(text: str) -> bytes:
    data = text.encode()
    return len(data).to_bytes(4, "little") + data


class _ChunkedMcapWriter(McapWriter):
    """rosbags' MCAP storage writer with a chosen chunk size, explicit flush and type hashes.

    rosbags closes a chunk only past 1 MiB and writes nothing else until then; this subclass
    closes chunks at :attr:`chunk_size` and on :meth:`flush`, after which the file holds every
    message written so far in complete chunks (the summary and footer come at close).
    """

    chunk_size: int = DEFAULT_CHUNK_SIZE

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        # As rosbags' own, plus rosbag2 Jazzy's ``topic_type_hash`` channel metadata.
        metadata = (
            _mcap_string("offered_qos_profiles")
            + _mcap_string(offered_qos_profiles)
            + _mcap_string("topic_type_hash")
            + _mcap_string(connection.digest)
        )
        ext = connection.ext
        assert isinstance(ext, ConnectionExtRosbag2)
        self.channels.append(
            _McapChannel(
                connection.id,
                connection.msgtype,
                connection.topic,
                ext.serialization_format,
                metadata,
            )
        )
        self.channel_stats[connection.id] = 0
        _write_channel(self.chunk.bio, self.channels[-1], self.schemas)

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        super().write(connection, timestamp, data)
        if self.chunk.bio.tell() >= self.chunk_size:
            self.close_chunk()

    def flush(self) -> None:
        """Close the pending chunk (if it holds messages) and flush the file to the OS."""
        if self.chunk.msgs:
            self.close_chunk()
        self.bio.flush()


class _Writer(Writer):
    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: _ChunkedMcapWriter}


class BagWriter:
    """Writes serialised (CDR) messages into a new, unsplit rosbag2 bag with MCAP storage.

    The bag is created (folder and ``.mcap`` file) by the constructor and finished by
    :meth:`close` (MCAP summary and footer, ``metadata.yaml``). Use it as a context manager or
    call :meth:`close`; a writer that is never closed still leaves every flushed chunk readable
    (see :func:`read_bag`).

    Args:
        path: Bag folder; must not exist yet (parents are created).
        typestore: Typestore that defines the message types (default: ROS 2 Jazzy).
        chunk_size: Uncompressed MCAP chunk size [bytes], in
            [:data:`MIN_CHUNK_SIZE`, :data:`MAX_CHUNK_SIZE`].
        custom_data: Key/value strings stored in ``metadata.yaml`` (``custom_data``).

    Raises:
        FileExistsError: ``path`` exists.
        ValueError: ``chunk_size`` is out of range.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        typestore: Typestore | None = None,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        custom_data: Mapping[str, str] | None = None,
    ) -> None:
        if not MIN_CHUNK_SIZE <= chunk_size <= MAX_CHUNK_SIZE:
            raise ValueError(
                f"chunk_size must be in [{MIN_CHUNK_SIZE}, {MAX_CHUNK_SIZE}], got {chunk_size}"
            )
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"{self.path} exists already; a bag is never overwritten")
        self._typestore = typestore if typestore is not None else jazzy_typestore()
        self._writer = _Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(str(key), str(value))
        self._writer.open()
        storage = self._writer.storage
        assert isinstance(storage, _ChunkedMcapWriter)
        storage.chunk_size = chunk_size
        self._storage: _ChunkedMcapWriter | None = storage
        self._connections: dict[str, Connection] = {}
        self._types: dict[str, str] = {}
        self._counts: dict[str, int] = {}

    @property
    def mcap_path(self) -> Path:
        """Path of the bag's MCAP file."""
        return self.path / f"{self.path.name}.mcap"

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._storage is None

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic (a copy)."""
        return dict(self._counts)

    @property
    def topics(self) -> dict[str, str]:
        """Registered topics and their types (a copy)."""
        return dict(self._types)

    def has_type(self, msgtype: str) -> bool:
        """Tell whether the typestore defines a message type.

        Args:
            msgtype: Type name, ``pkg/msg/Name``.

        Returns:
            True if :meth:`add_topic` can register it without an explicit definition.
        """
        return msgtype in self._typestore.fielddefs

    def type_hash(self, msgtype: str) -> str:
        """Return the typestore's RIHS01 hash of a message type.

        Args:
            msgtype: Type name, ``pkg/msg/Name``.

        Returns:
            ``RIHS01_<hex>``.

        Raises:
            UnknownTypeError: The type is not in the typestore.
        """
        if not self.has_type(msgtype):
            raise UnknownTypeError(msgtype)
        return self._typestore.hash_rihs01(msgtype)

    def add_topic(
        self,
        name: str,
        msgtype: str,
        qos_yaml: str = "",
        *,
        msgdef: str | None = None,
        rihs01: str | None = None,
    ) -> None:
        """Register a topic (one MCAP channel, with its schema on first use of the type).

        Args:
            name: Topic name.
            msgtype: Type name, ``pkg/msg/Name``.
            qos_yaml: Offered QoS profiles in rosbag2 format (see :func:`qos_to_yaml`).
            msgdef: Message definition text (``ros2msg``), for a type the typestore lacks;
                needs ``rihs01`` too.
            rihs01: Type hash ``RIHS01_<hex>`` matching ``msgdef``.

        Raises:
            UnknownTypeError: The type is unknown and no definition was given.
            ValueError: The topic is already registered, or the QoS text is malformed.
            RuntimeError: The bag is closed.
        """
        if self._storage is None:
            raise RuntimeError(f"bag {self.path} is closed")
        if name in self._connections:
            raise ValueError(f"topic {name} is already registered")
        profiles = qos_from_yaml(qos_yaml)
        if msgdef is not None and rihs01 is not None:
            conn = self._writer.add_connection(
                name, msgtype, msgdef=msgdef, rihs01=rihs01, offered_qos_profiles=profiles
            )
        else:
            if not self.has_type(msgtype):
                raise UnknownTypeError(msgtype)
            conn = self._writer.add_connection(
                name, msgtype, typestore=self._typestore, offered_qos_profiles=profiles
            )
        self._connections[name] = conn
        self._types[name] = msgtype
        self._counts[name] = 0

    def write(self, topic: str, t_ns: int, data: bytes | memoryview) -> None:
        """Append one serialised message.

        Args:
            topic: A registered topic.
            t_ns: Timestamp [ns] (MCAP ``log_time`` and ``publish_time``; rosbag2's
                receive time).
            data: CDR bytes, written unchanged.

        Raises:
            KeyError: The topic is not registered.
            RuntimeError: The bag is closed.
        """
        if self._storage is None:
            raise RuntimeError(f"bag {self.path} is closed")
        self._writer.write(self._connections[topic], t_ns, data)
        self._counts[topic] += 1

    def flush(self) -> None:
        """Close the pending chunk and hand the file data to the OS.

        After this, every message written so far survives the death of the process
        (SIGKILL); only a machine crash can lose data the OS has not written to disk yet.
        """
        if self._storage is not None:
            self._storage.flush()

    def close(self) -> None:
        """Finish the bag: last chunk, MCAP summary and footer, ``metadata.yaml``.

        Calling it again does nothing.
        """
        if self._storage is None:
            return
        self._storage = None
        self._writer.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


# ---------------------------------------------------------------------------- bag reading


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


class BagError(ValueError):
    """Not a bag, or not readable (the message says why)."""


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


def _scan_records(path: str | Path) -> Iterator[Any]:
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
    for record in _scan_records(path):
        if isinstance(record, Schema):
            schemas[record.id] = record.name
        elif isinstance(record, Channel):
            channels[record.id] = (record.topic, schemas.get(record.schema_id, ""))
        elif isinstance(record, Message) and record.channel_id in channels:
            topic, msgtype = channels[record.channel_id]
            yield RawMessage(topic, msgtype, record.log_time, bytes(record.data))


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
        for record in _scan_records(src):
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

