"""ROS 2 transport (rclpy) and the perception node as a managed (lifecycle) node.

Messages travel as serialised CDR: subscriptions are `raw=True` and publishers get the bytes
`messages.py` makes, so rclpy only supplies type support and nothing is converted twice. A
type rclpy has no type support for - our slotlifter_msgs until an interface package is built,
vision_msgs where it is not installed - is not published over ROS 2 (`UnsupportedType`).

Lifecycle: configure = read and check parameters, load the rig and the model (a bad
parameter fails the transition, naming it); activate = subscribe, advertise, start inference;
deactivate = stop and remove them again; cleanup = unload. `--autostart` runs configure and
activate at start-up (what the launch file uses). Every parameter is declared from
`NodeParams`, with its doc, range and read-only flag.
"""

from __future__ import annotations

import argparse
import dataclasses
import faulthandler
import importlib
import signal
import sys
from typing import Any, Callable

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterUninitializedException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from slotlifter_node import messages
from slotlifter_node.node.params import NodeParams, ParamsError
from slotlifter_node.transport.base import BEST_EFFORT, TRANSIENT_LOCAL, Publisher, QosSettings, Transport, UnsupportedType

NODE_NAME = "slotlifter_node"


def ros_qos(qos: QosSettings) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=qos.depth,
        reliability=ReliabilityPolicy.BEST_EFFORT if qos.reliability == BEST_EFFORT else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if qos.durability == TRANSIENT_LOCAL else DurabilityPolicy.VOLATILE,
    )


def ros_message_class(typename: str) -> type:
    """'sensor_msgs/msg/Image' -> sensor_msgs.msg.Image, or UnsupportedType when not installed."""
    package, _, name = typename.split("/")
    try:
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except (ImportError, AttributeError):
        raise UnsupportedType(f"no rclpy type support for {typename} (package {package} not installed)") from None


class Ros2Transport(Transport):
    """Topics of one rclpy node; `close()` removes what it created (the node stays)."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self._entities: list[Any] = []

    def advertise(self, topic: str, typename: str, qos: QosSettings) -> Publisher:
        publisher = self.node.create_publisher(ros_message_class(typename), topic, ros_qos(qos))
        self._entities.append(publisher)
        return _Ros2Publisher(publisher, typename)

    def subscribe(self, topic: str, typename: str, qos: QosSettings, callback: Callable[[Any], None]) -> None:
        def on_bytes(data: bytes) -> None:
            callback(messages.deserialize(data, typename))

        self._entities.append(self.node.create_subscription(ros_message_class(typename), topic, on_bytes, ros_qos(qos), raw=True))

    def close(self) -> None:
        for entity in self._entities:
            destroy = self.node.destroy_publisher if hasattr(entity, "publish") else self.node.destroy_subscription
            destroy(entity)
        self._entities.clear()


class _Ros2Publisher(Publisher):
    def __init__(self, publisher: Any, typename: str) -> None:
        self._publisher, self._typename = publisher, typename

    def publish(self, message: Any) -> None:
        if message.__msgtype__ != self._typename:
            raise TypeError(f"publisher of {self._typename} got a {message.__msgtype__}")
        self._publisher.publish(messages.serialize(message))


# --- parameters ---------------------------------------------------------------------------------

def declare_parameters(node: Node) -> None:
    """Declare every NodeParams field (read-only, with doc and range); refuse unknown overrides."""
    fields = dataclasses.fields(NodeParams)
    unknown = sorted(set(node._parameter_overrides) - {spec.name for spec in fields} - {"use_sim_time"})  # rclpy has no public accessor
    if unknown:
        raise ParamsError(f"node {node.get_name()}: unknown parameter(s) {unknown}")
    for spec in fields:
        default = spec.default
        descriptor = _descriptor(spec)
        try:
            node.declare_parameter(spec.name, Parameter.Type.STRING_ARRAY if default == () else default, descriptor)
        except Exception as error:  # rclpy raises several unrelated exception types for a bad override
            raise ParamsError(f"parameter {spec.name!r}: {error}") from None


def _descriptor(spec: dataclasses.Field) -> ParameterDescriptor:
    meta = spec.metadata
    descriptor = ParameterDescriptor(description=meta["doc"], read_only=True)
    if meta["choices"]:
        descriptor.additional_constraints = f"one of {list(meta['choices'])}"
    if meta["low"] is not None and spec.type == "int":
        descriptor.integer_range = [IntegerRange(from_value=int(meta["low"]), to_value=int(meta["high"]), step=1)]
    elif meta["low"] is not None:
        descriptor.floating_point_range = [FloatingPointRange(from_value=float(meta["low"]), to_value=float(meta["high"]), step=0.0)]
    return descriptor


def read_parameters(node: Node) -> NodeParams:
    values = {}
    for spec in dataclasses.fields(NodeParams):
        try:
            values[spec.name] = node.get_parameter(spec.name).value
        except ParameterUninitializedException:  # an empty list has no ROS type: declared typed, left unset
            values[spec.name] = spec.default
    return NodeParams.from_mapping(values, f"node {node.get_name()}")


# --- the lifecycle node -------------------------------------------------------------------------

class SlotlifterLifecycleNode(LifecycleNode):
    """The perception node as a ROS 2 managed node (see the module docstring)."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__(NODE_NAME, **node_options)
        declare_parameters(self)
        self._loaded = None  # (params, rig, pipeline) between configure and cleanup
        self._runner = None
        self._transport: Ros2Transport | None = None

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        from slotlifter_node.node.build import NodeSetupError, load_node

        try:
            params = read_parameters(self)
            self._loaded = (params, *load_node(params))
        except (ParamsError, NodeSetupError) as error:
            self.get_logger().error(f"configure failed: {error}")
            return TransitionCallbackReturn.FAILURE
        self.get_logger().info(f"configured: rig {params.rig_file}, checkpoint {params.checkpoint}")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        from slotlifter_node.node.runner import NodeRunner

        params, rig, pipeline = self._loaded
        self._transport = Ros2Transport(self)
        self._runner = NodeRunner(params, rig, pipeline, self._transport, node_name=self.get_name())
        self._runner.start()
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_runner()
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._loaded = None
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_runner()
        return TransitionCallbackReturn.SUCCESS

    def _stop_runner(self) -> None:
        if self._runner is not None:
            self._runner.stop()
            self._transport.close()
            self._runner = self._transport = None


def main(argv: list[str] | None = None) -> int:
    """`slotlifter_ros2_node [--autostart] --ros-args ...`; Ctrl-C shuts down cleanly."""
    argv = sys.argv if argv is None else argv
    rclpy.init(args=argv)
    parser = argparse.ArgumentParser(prog="slotlifter_ros2_node")
    parser.add_argument("--autostart", action="store_true", help="configure and activate at start-up")
    args = parser.parse_args(rclpy.utilities.remove_ros_args(argv)[1:])
    try:
        node = SlotlifterLifecycleNode()
    except ParamsError as error:
        print(f"slotlifter_node: {error}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    # Every callback here only decodes and queues (inference has its own thread), so one thread
    # is enough; rclpy's MultiThreadedExecutor has known shutdown races (ros2/rclpy#1724).
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    # `kill -USR1` prints every thread's stack: how to see where a node that will not stop is stuck
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    status = 0
    if args.autostart:
        if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            status = 2
        else:
            node.trigger_activate()
    try:
        # spin_once with a timeout instead of spin(): rclpy's SIGTERM handler shuts the context
        # down, and a spin() caught waiting at that moment could miss it and never return (seen
        # once in CI, session 15); rclpy.ok() is checked at least every half second instead
        while status == 0 and rclpy.ok():
            executor.spin_once(timeout_sec=0.5)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node._stop_runner()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":
    sys.exit(main())
