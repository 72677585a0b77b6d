"""Zenoh transport, wire-compatible with ROS 2's rmw_zenoh (for ROS-free deployments).

What rmw_zenoh puts on the wire, and so what this does:
- data key expression `<domain>/<topic>/<pkg>::msg::dds_::<Type>_/<RIHS01 type hash>`, the
  topic fully qualified without its leading slash (rosbags computes the hash);
- payload: the CDR bytes of the message with their encapsulation header;
- attachment: u64 sequence number, i64 source timestamp (ns), u8 GID length, the 16-byte GID;
- liveliness tokens `@ros2_lv/<domain>/<zid>/<node id>/<entity id>/<NN|MP|MS>/%/<namespace>/
  <node>[/<topic>/<type>/<hash>/<qos>]`, names with '/' mangled to '%', so `ros2 topic list`
  over rmw_zenoh (and other rmw_zenoh peers) see our node and its topics.
Keep-last publishers drop under congestion, as rmw_zenoh's do, so a slow subscriber never
blocks the node. Sessions are peers with explicit endpoints; multicast scouting is off by
default so tests stay on loopback.
"""

from __future__ import annotations

import itertools
import json
import os
import struct
import threading
import time
from typing import Any, Callable

import zenoh

from slotlifter_node import messages
from slotlifter_node.transport.base import BEST_EFFORT, TRANSIENT_LOCAL, Publisher, QosSettings, Transport

ADMIN_SPACE = "@ros2_lv"


def dds_type_name(typename: str) -> str:
    """'sensor_msgs/msg/Image' -> 'sensor_msgs::msg::dds_::Image_' (the DDS-mangled name rmw uses)."""
    package, kind, name = typename.split("/")
    return f"{package}::{kind}::dds_::{name}_"


def mangle(name: str) -> str:
    return name.replace("/", "%") if name and name != "/" else "%"


def qos_token(qos: QosSettings) -> str:
    """rmw_zenoh's compact QoS string; empty fields mean the default (reliable, volatile)."""
    reliability = "2" if qos.reliability == BEST_EFFORT else ""
    durability = "1" if qos.durability == TRANSIENT_LOCAL else ""
    return f"{reliability}:{durability}:,{qos.depth}:,:,:,,"


def attachment(sequence: int, timestamp_ns: int, gid: bytes) -> bytes:
    return struct.pack("<QqB", sequence, timestamp_ns, len(gid)) + gid


def parse_attachment(data: bytes) -> tuple[int, int, bytes]:
    """-> (sequence number, source timestamp ns, GID)."""
    sequence, timestamp_ns, length = struct.unpack_from("<QqB", data)
    return sequence, timestamp_ns, bytes(data[17:17 + length])


class ZenohTransport(Transport):
    """A Zenoh peer session speaking rmw_zenoh's format.

    listen / connect: endpoints such as "tcp/127.0.0.1:7447"; the defaults (listen on loopback
    7447, connect nowhere) make the first process the one others connect to. domain_id
    defaults to $ROS_DOMAIN_ID or 0.
    """

    def __init__(self, node_name: str = "slotlifter_node", namespace: str = "/", *, domain_id: int | None = None,
                 listen: tuple[str, ...] = ("tcp/127.0.0.1:7447",), connect: tuple[str, ...] = (),
                 multicast_scouting: bool = False) -> None:
        self.domain_id = int(os.environ.get("ROS_DOMAIN_ID", 0)) if domain_id is None else domain_id
        self.namespace = "/" + namespace.strip("/") if namespace.strip("/") else "/"
        self.node_name = node_name
        config = zenoh.Config()
        config.insert_json5("mode", json.dumps("peer"))
        config.insert_json5("listen/endpoints", json.dumps(list(listen)))
        config.insert_json5("connect/endpoints", json.dumps(list(connect)))
        config.insert_json5("scouting/multicast/enabled", json.dumps(multicast_scouting))
        self.session = zenoh.open(config)
        self._zid = str(self.session.info.zid())
        self._entity_ids = itertools.count(1)
        self._node_id = 0
        self._tokens = [self.session.liveliness().declare_token(self._node_token())]
        self._subscribers: list[Any] = []

    def fully_qualified(self, topic: str) -> str:
        return topic if topic.startswith("/") else f"{self.namespace.rstrip('/')}/{topic}"

    def key_expr(self, topic: str, typename: str) -> str:
        return f"{self.domain_id}/{self.fully_qualified(topic).lstrip('/')}/{dds_type_name(typename)}/{messages.type_hash(typename)}"

    def advertise(self, topic: str, typename: str, qos: QosSettings) -> Publisher:
        self._declare_endpoint("MP", topic, typename, qos)
        publisher = self.session.declare_publisher(self.key_expr(topic, typename), congestion_control=zenoh.CongestionControl.DROP,
                                                   express=qos.durability == TRANSIENT_LOCAL)
        return _ZenohPublisher(publisher, typename, os.urandom(16))

    def subscribe(self, topic: str, typename: str, qos: QosSettings, callback: Callable[[Any], None]) -> None:
        self._declare_endpoint("MS", topic, typename, qos)

        def on_sample(sample: zenoh.Sample) -> None:
            callback(messages.deserialize(sample.payload.to_bytes(), typename))

        self._subscribers.append(self.session.declare_subscriber(self.key_expr(topic, typename), on_sample))

    def wait_for_subscriber(self, topic: str, typename: str, timeout_s: float) -> bool:
        """Wait until some peer subscribes to the topic (its liveliness token is up)."""
        pattern = (f"{ADMIN_SPACE}/{self.domain_id}/*/*/*/MS/%/*/*/{mangle(self.fully_qualified(topic))}/"
                   f"{dds_type_name(typename)}/{messages.type_hash(typename)}/*")
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if any(reply.ok is not None for reply in self.session.liveliness().get(pattern, timeout=1.0)):
                return True
            time.sleep(0.2)
        return False

    def close(self) -> None:
        for entity in (*self._subscribers, *self._tokens):
            entity.undeclare()
        self.session.close()

    def _node_token(self) -> str:
        return f"{ADMIN_SPACE}/{self.domain_id}/{self._zid}/{self._node_id}/{self._node_id}/NN/%/{mangle(self.namespace)}/{self.node_name}"

    def _declare_endpoint(self, kind: str, topic: str, typename: str, qos: QosSettings) -> None:
        token = (f"{ADMIN_SPACE}/{self.domain_id}/{self._zid}/{self._node_id}/{next(self._entity_ids)}/{kind}/%/"
                 f"{mangle(self.namespace)}/{self.node_name}/{mangle(self.fully_qualified(topic))}/"
                 f"{dds_type_name(typename)}/{messages.type_hash(typename)}/{qos_token(qos)}")
        self._tokens.append(self.session.liveliness().declare_token(token))


class _ZenohPublisher(Publisher):
    def __init__(self, publisher: Any, typename: str, gid: bytes) -> None:
        self._publisher, self._typename, self._gid = publisher, typename, gid
        self._sequence = itertools.count(1)
        self._lock = threading.Lock()  # sequence numbers must follow publication order

    def publish(self, message: Any) -> None:
        if message.__msgtype__ != self._typename:
            raise TypeError(f"publisher of {self._typename} got a {message.__msgtype__}")
        payload = messages.serialize(message)
        with self._lock:
            self._publisher.put(payload, attachment=attachment(next(self._sequence), time.time_ns(), self._gid))
