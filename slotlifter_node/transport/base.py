"""The one small interface every middleware adapter implements, and the in-process one.

A transport moves ROS 2 messages (the rosbags objects `messages.py` makes) between topics:
`subscribe(topic, type, qos, callback)` and `advertise(topic, type, qos).publish(message)`.
Everything a node does with them - decoding images, encoding results, diagnostics - is in
`node/runner.py` and the same for every transport, so an adapter stays one thin file.

A transport that cannot carry a type (rclpy has no type support for our own messages without a
generated interface package) raises `UnsupportedType` from `advertise`/`subscribe`.
"""

from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from collections import defaultdict
from dataclasses import dataclass
from typing import Any, Callable

from slotlifter_node import messages

RELIABLE, BEST_EFFORT = "reliable", "best_effort"
VOLATILE, TRANSIENT_LOCAL = "volatile", "transient_local"


class UnsupportedType(RuntimeError):
    """This transport cannot carry the message type."""


@dataclass(frozen=True)
class QosSettings:
    """ROS 2 QoS, keep-last history: reliability ("reliable" | "best_effort"), durability
    ("volatile" | "transient_local"), depth (messages kept)."""

    reliability: str = RELIABLE
    durability: str = VOLATILE
    depth: int = 10


SENSOR_DATA = QosSettings(BEST_EFFORT, VOLATILE, 5)  # rclpy's qos_profile_sensor_data


class Publisher(ABC):
    @abstractmethod
    def publish(self, message: Any) -> None:
        """Send one message (a rosbags object of the advertised type)."""


class Transport(ABC):
    """A middleware: topics carrying ROS 2 messages. Callbacks may run on the transport's threads."""

    @abstractmethod
    def advertise(self, topic: str, typename: str, qos: QosSettings) -> Publisher: ...

    @abstractmethod
    def subscribe(self, topic: str, typename: str, qos: QosSettings, callback: Callable[[Any], None]) -> None: ...

    def close(self) -> None:
        """Release the middleware's resources (sessions, sockets)."""


class InProcessTransport(Transport):
    """Topics inside one process, for tests and the demo.

    Every message goes through CDR on the way (serialised once, deserialised per subscriber),
    so that what in-process tests check is what the wire carries. Callbacks run in the
    publisher's thread, as with an intra-process ROS executor.
    """

    def __init__(self) -> None:
        self._subscribers: dict[str, list[tuple[str, Callable[[Any], None]]]] = defaultdict(list)
        self._lock = threading.Lock()

    def advertise(self, topic: str, typename: str, qos: QosSettings) -> Publisher:
        return _InProcessPublisher(self, topic, typename)

    def subscribe(self, topic: str, typename: str, qos: QosSettings, callback: Callable[[Any], None]) -> None:
        with self._lock:
            self._subscribers[topic].append((typename, callback))

    def _deliver(self, topic: str, typename: str, data: bytes) -> None:
        with self._lock:
            subscribers = list(self._subscribers[topic])
        for wanted, callback in subscribers:
            if wanted != typename:
                raise TypeError(f"topic {topic!r}: published as {typename}, subscribed as {wanted}")
            callback(messages.deserialize(data, typename))


class _InProcessPublisher(Publisher):
    def __init__(self, bus: InProcessTransport, topic: str, typename: str) -> None:
        self._bus, self._topic, self._typename = bus, topic, typename

    def publish(self, message: Any) -> None:
        if message.__msgtype__ != self._typename:
            raise TypeError(f"topic {self._topic!r} carries {self._typename}, got a {message.__msgtype__}")
        self._bus._deliver(self._topic, self._typename, messages.serialize(message))
