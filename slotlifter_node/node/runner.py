"""The node on a transport: topics in and out around a `NodeCore`, the same for every middleware.

`NodeRunner` subscribes to each camera's Image and CameraInfo, feeds the core, and publishes
every result as SlotObjectArray, PointCloud2, one label Image per camera, Detection3DArray and
MarkerArray, plus periodic diagnostics. Outputs may also go to extra transports (the Foxglove
sink); a type a transport cannot carry is skipped there with one warning.

With `depth_topic` set it also takes each camera's registered depth image: a depth image
arriving before the colour image of the same stamp (within `sync_slop_s`) goes with it; a colour
image whose depth has not arrived goes without (the pipeline then uses its rendered depth).

`FrameSetPublisher` is the other end: what a camera driver publishes, used by the simulated rig.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any, Callable

import numpy as np

from slotlifter_node import messages, ros_codecs
from slotlifter_node.frames import FrameSet, SceneObjects
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.rig import Rig
from slotlifter_node.node.core import NodeCore, Pipeline
from slotlifter_node.node.params import NodeParams
from slotlifter_node.node.sync import DepthBuffer
from slotlifter_node.transport.base import Publisher, QosSettings, Transport, UnsupportedType

log = logging.getLogger(__name__)


def image_qos(params: NodeParams) -> QosSettings:
    return QosSettings(params.image_qos_reliability, params.image_qos_durability, params.image_qos_depth)


def output_qos(params: NodeParams) -> QosSettings:
    return QosSettings(params.output_qos_reliability, params.output_qos_durability, params.output_qos_depth)


def node_cameras(params: NodeParams, rig: Rig) -> tuple[Camera, ...]:
    """The rig's cameras the node uses: `camera_names`, or all of them."""
    return rig.subset(params.camera_names).cameras if params.camera_names else rig.cameras


class _Outputs:
    """One topic's publishers on the main transport and the extra ones (None where unsupported)."""

    def __init__(self, transports: list[Transport], topic: str, typename: str, qos: QosSettings) -> None:
        self.publishers: list[Publisher] = []
        for transport in transports:
            try:
                self.publishers.append(transport.advertise(topic, typename, qos))
            except UnsupportedType as error:
                log.warning("%s: not publishing %s on %s: %s", type(transport).__name__, typename, topic, error)

    def publish(self, message: Any) -> None:
        for publisher in self.publishers:
            publisher.publish(message)


class NodeRunner:
    """A running perception node: `start()`, then images flow in and results out; `stop()`."""

    def __init__(self, params: NodeParams, rig: Rig, pipeline: Pipeline, transport: Transport,
                 extra_outputs: tuple[Transport, ...] = (), node_name: str = "slotlifter_node") -> None:
        self.params, self.rig, self.node_name = params, rig, node_name
        self.cameras = node_cameras(params, rig)
        self.frame_id = params.frame_id or rig.frame_id
        self.core = NodeCore(params, self.cameras, self.frame_id, pipeline, self._publish_results)
        outputs, qos = [transport, *extra_outputs], output_qos(params)
        self._objects = _Outputs(outputs, params.objects_topic, messages.SLOT_OBJECT_ARRAY, qos)
        self._cloud = _Outputs(outputs, params.cloud_topic, messages.POINT_CLOUD2, qos)
        self._detections = _Outputs(outputs, params.detections_topic, messages.DETECTION3D_ARRAY, qos)
        self._markers = _Outputs(outputs, params.markers_topic, messages.MARKER_ARRAY, qos)
        self._labels = {camera.name: _Outputs(outputs, params.labels_topic.format(camera=camera.name), messages.IMAGE, qos)
                        for camera in self.cameras}
        self._diagnostics = _Outputs(outputs, params.diagnostics_topic, messages.DIAGNOSTIC_ARRAY, qos)
        self._depths = {camera.name: DepthBuffer(params.sync_queue_size, int(params.sync_slop_s * 1e9)) for camera in self.cameras}
        for camera in self.cameras:
            transport.subscribe(params.image_topic.format(camera=camera.name), messages.IMAGE, image_qos(params),
                                self._image_callback(camera.name))
            if params.depth_topic:
                transport.subscribe(params.depth_topic.format(camera=camera.name), messages.IMAGE, image_qos(params),
                                    self._depth_callback(camera.name))
            transport.subscribe(params.camera_info_topic.format(camera=camera.name), messages.CAMERA_INFO, image_qos(params),
                                self._camera_info_callback(camera))
        self._stopping = threading.Event()
        self._diagnostics_thread = threading.Thread(target=self._diagnostics_loop, name="slotlifter-diagnostics", daemon=True)

    def start(self) -> None:
        self.core.start()
        self._diagnostics_thread.start()

    def stop(self) -> None:
        self._stopping.set()
        self.core.stop()
        if self._diagnostics_thread.is_alive():
            self._diagnostics_thread.join()

    def _image_callback(self, camera_name: str) -> Callable[[Any], None]:
        def deliver(rgb: np.ndarray, stamp_ns: int) -> None:
            self.core.on_image(camera_name, rgb, stamp_ns, self._depths[camera_name].take(stamp_ns))
        return _decoding(ros_codecs.image_to_rgb, f"camera {camera_name!r} image", deliver)

    def _depth_callback(self, camera_name: str) -> Callable[[Any], None]:
        return _decoding(ros_codecs.image_to_depth, f"camera {camera_name!r} depth", self._depths[camera_name].add)

    def _camera_info_callback(self, rig_camera: Camera) -> Callable[[Any], None]:
        def on_camera_info(message: Any) -> None:
            try:
                camera = ros_codecs.camera_info_to_camera(message, rig_camera.name, rig_camera.cam_to_world,
                                                          f"camera {rig_camera.name!r} camera_info")
            except ros_codecs.RosDecodeError as error:
                log.warning("%s", error)
                return
            self.core.on_camera_info(camera)
        return on_camera_info

    def _publish_results(self, scene: SceneObjects) -> None:
        self._objects.publish(messages.slot_object_array(scene, self.params.label_encoding))
        self._cloud.publish(messages.point_cloud(scene.objects, scene.stamp_ns, scene.frame_id))
        for camera_name, labels in scene.labels.items():
            if camera_name in self._labels:
                self._labels[camera_name].publish(messages.label_image(labels, scene.stamp_ns, camera_name, self.params.label_encoding))
        self._detections.publish(messages.detections(scene))
        self._markers.publish(messages.markers(scene))

    def _diagnostics_loop(self) -> None:
        while not self._stopping.wait(self.params.diagnostics_period_s):
            self.publish_diagnostics()

    def publish_diagnostics(self) -> None:
        self._diagnostics.publish(messages.diagnostic_array(self.core.diagnostics(), time.time_ns(), self.node_name))


def _decoding(decode: Callable[[Any, str], np.ndarray], where: str, deliver: Callable[[np.ndarray, int], None]) -> Callable[[Any], None]:
    """A subscription callback: decode an Image, hand it on with its stamp; a bad one is logged and skipped."""
    def callback(message: Any) -> None:
        try:
            pixels = decode(message, where)
        except ros_codecs.RosDecodeError as error:
            log.warning("%s", error)
            return
        deliver(pixels, messages.stamp_ns(message.header))
    return callback


class FrameSetPublisher:
    """Publishes frame sets as camera drivers do: per camera an rgb8 Image and its CameraInfo."""

    def __init__(self, transport: Transport, params: NodeParams, cameras: tuple[Camera, ...]) -> None:
        qos = image_qos(params)
        self._images = {c.name: transport.advertise(params.image_topic.format(camera=c.name), messages.IMAGE, qos) for c in cameras}
        self._infos = {c.name: transport.advertise(params.camera_info_topic.format(camera=c.name), messages.CAMERA_INFO, qos)
                       for c in cameras}
        self._depths = ({c.name: transport.advertise(params.depth_topic.format(camera=c.name), messages.IMAGE, qos) for c in cameras}
                        if params.depth_topic else {})

    def publish(self, frame_set: FrameSet) -> None:
        for name, frame in frame_set.frames.items():
            self._infos[name].publish(messages.camera_info(frame.camera, frame.stamp_ns))
            if name in self._depths and frame.depth is not None:  # before the image, so that it can go with it
                self._depths[name].publish(messages.depth_image(frame.depth, frame.stamp_ns, name))
            self._images[name].publish(messages.camera_image(frame))
