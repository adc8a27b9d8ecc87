"""A minimal client of the Foxglove WebSocket protocol for the live-view tests.

Written from the protocol's specification (``foxglove.sdk.v1``; the ws-protocol of
foxglove/ws-protocol): JSON text frames ``serverInfo``, ``advertise``, ``unadvertise``,
``status``; the client sends ``subscribe``; binary frames are opcode 1 (message data: uint32
subscription id, uint64 log time [ns], payload) and opcode 2 (time: uint64 [ns]), little endian.
"""

from __future__ import annotations

import json
import struct
import time
from contextlib import ExitStack
from dataclasses import dataclass, field

from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01
TIME = 0x02


@dataclass
class Received:
    """What the client got: channels by id, messages by topic as (log time ns, payload)."""

    server_info: dict | None = None
    channels: dict[int, dict] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)
    times: list[int] = field(default_factory=list)


class FoxgloveClient:
    """Connects (retrying until ``timeout_s``), subscribes to topics once advertised."""

    def __init__(self, url: str, timeout_s: float = 60.0) -> None:
        deadline = time.monotonic() + timeout_s
        self._stack = ExitStack()
        while True:
            try:
                self.ws = self._stack.enter_context(connect(
                    url, subprotocols=[SUBPROTOCOL], open_timeout=10, max_size=None))
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        self.got = Received()
        self._subscribed: dict[int, str] = {}  # subscription id -> topic
        self._wanted: set[str] = set()

    def want(self, *topics: str) -> None:
        """Subscribe to these topics as soon as they are advertised."""
        self._wanted.update(topics)
        self._subscribe_new()

    def _subscribe_new(self) -> None:
        subs = []
        for cid, ch in self.got.channels.items():
            if ch["topic"] in self._wanted and cid not in self._subscribed:
                self._subscribed[cid] = ch["topic"]
                subs.append({"id": cid, "channelId": cid})
        if subs:
            self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def pump(self, timeout_s: float = 0.5) -> None:
        """Take one frame (or return after ``timeout_s``)."""
        try:
            frame = self.ws.recv(timeout=timeout_s)
        except TimeoutError:
            return
        if isinstance(frame, str):
            msg = json.loads(frame)
            op = msg.get("op")
            if op == "serverInfo":
                self.got.server_info = msg
            elif op == "advertise":
                for ch in msg["channels"]:
                    self.got.channels[int(ch["id"])] = ch
                self._subscribe_new()
            elif op == "unadvertise":
                for cid in msg["channelIds"]:
                    self.got.channels.pop(int(cid), None)
            return
        if frame[0] == MESSAGE_DATA:
            sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
            topic = self._subscribed[sub_id]
            self.got.messages.setdefault(topic, []).append((log_time, bytes(frame[13:])))
        elif frame[0] == TIME:
            self.got.times.append(struct.unpack_from("<Q", frame, 1)[0])

    def pump_until(self, done, timeout_s: float) -> bool:
        """Pump until ``done(received)`` or ``timeout_s`` passed; whether it came true."""
        deadline = time.monotonic() + timeout_s
        while not done(self.got):
            if time.monotonic() > deadline:
                return False
            self.pump(0.2)
        return True

    def close(self) -> None:
        self._stack.close()
