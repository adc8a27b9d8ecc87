"""Writing rosbag2 bags: :class:`BagWriter`, serialised (CDR) messages into one MCAP file.

Bags are rosbag2 bags (``metadata.yaml`` + one ``<name>.mcap`` file, metadata version 9, the
format of ROS 2 Jazzy), written with rosbags' :class:`~rosbags.rosbag2.Writer`. Two things are
added on top of the stock MCAP storage writer:

* a configurable chunk size and :meth:`BagWriter.flush`, which closes the pending chunk and
  hands it to the operating system, so a recorder killed with SIGKILL loses at most the
  messages received since the last flush;
* the per-channel ``topic_type_hash`` metadata that rosbag2 Jazzy writes beside
  ``offered_qos_profiles``.

No ``rclpy``: the ``usv_recorder`` node (``usv_control.nodes.recorder``) is a thin layer that
feeds a :class:`BagWriter` from the ROS graph.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from types import TracebackType

from rosbags.interfaces import Connection, ConnectionExtRosbag2
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import Channel as _McapChannel
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.rosbag2.storage_mcap import write_channel as _write_channel
from rosbags.typesys.store import Typestore

from usv_control.bags.errors import UnknownTypeError
from usv_control.bags.qos import qos_from_yaml
from usv_control.bags.typestore import jazzy_typestore

__all__ = ["DEFAULT_CHUNK_SIZE", "MAX_CHUNK_SIZE", "MIN_CHUNK_SIZE", "BagWriter"]

#: Default uncompressed chunk size [bytes]: ~0.35 s of a 1 kHz Odometry stream.
DEFAULT_CHUNK_SIZE = 256 * 1024
#: Smallest accepted chunk size [bytes].
MIN_CHUNK_SIZE = 4 * 1024
#: Largest accepted chunk size [bytes] (rosbags' own, fixed, chunk size).
MAX_CHUNK_SIZE = 1024 * 1024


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
    (see :func:`~usv_control.bags.reader.read_bag`).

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
            qos_yaml: Offered QoS profiles in rosbag2 format (see
                :func:`~usv_control.bags.qos.qos_to_yaml`).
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
