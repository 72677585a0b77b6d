"""Foxglove sink: a live WebSocket view (127.0.0.1) of what the node publishes, and MCAP logging.

It is an output-only `Transport`: each advertised topic becomes a Foxglove channel carrying
the same ROS 2 CDR bytes as the other transports, with the ros2msg schema from `messages.py`,
so Foxglove shows the PointCloud2 clouds, MarkerArray boxes and label Images as it shows a
ROS 2 bag, and the MCAP file is readable by any ROS 2 MCAP tool.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import foxglove

from slotlifter_node import messages
from slotlifter_node.transport.base import Publisher, QosSettings, Transport, UnsupportedType


class FoxgloveSink(Transport):
    """mcap_path: where to log (None = no file); port: WebSocket server port (None = no server)."""

    def __init__(self, mcap_path: str | Path | None = None, port: int | None = None, host: str = "127.0.0.1") -> None:
        if mcap_path is None and port is None:
            raise ValueError("FoxgloveSink needs an MCAP path, a server port, or both")
        self._context = foxglove.Context()
        self.mcap_path = Path(mcap_path) if mcap_path is not None else None
        self._writer = None
        if self.mcap_path is not None:
            self.mcap_path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = foxglove.open_mcap(str(self.mcap_path), allow_overwrite=True, context=self._context)
        self._server = foxglove.start_server(host=host, port=port, context=self._context) if port is not None else None

    @property
    def port(self) -> int | None:
        return self._server.port if self._server is not None else None

    def advertise(self, topic: str, typename: str, qos: QosSettings) -> Publisher:
        schema = foxglove.Schema(name=typename, encoding="ros2msg", data=messages.message_definition(typename).encode())
        channel = foxglove.Channel("/" + topic.lstrip("/"), schema=schema, message_encoding="cdr", context=self._context)
        return _FoxglovePublisher(channel)

    def subscribe(self, topic: str, typename: str, qos: QosSettings, callback: Callable[[Any], None]) -> None:
        raise UnsupportedType("the Foxglove sink only records and serves; it has no inputs")

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
        if self._server is not None:
            self._server.stop()


class _FoxglovePublisher(Publisher):
    def __init__(self, channel: foxglove.Channel) -> None:
        self._channel = channel

    def publish(self, message: Any) -> None:
        self._channel.log(messages.serialize(message))
