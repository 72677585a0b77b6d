"""Example downstream client: top-down grasp candidates from the node's object cloud.

It shows how to consume the node's output with nothing but the standard PointCloud2 it
publishes (fields x, y, z, rgb, object_id, confidence): split the cloud by object_id, then per
object take the centroid, the principal axis of its footprint on the table (PCA of x, y) and the
width across that axis, which is how far a parallel gripper closing across the object must open.

    python -m slotlifter_node.examples.grasp_client --connect tcp/127.0.0.1:7447   # over Zenoh

`slotlifter launch` and `slotlifter demo` run it in-process.
"""

from __future__ import annotations

import argparse
import sys
import threading
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from slotlifter_node import messages
from slotlifter_node.node.params import NodeParams
from slotlifter_node.transport.base import QosSettings, Transport


@dataclass(frozen=True)
class GraspCandidate:
    """A top-down parallel-jaw grasp of one object, in the cloud's frame (metres).

    centroid: (3,) mean of the object's points.
    principal_axis: (3,) unit vector in the table plane along the object's long side.
    closing_axis: (3,) unit vector in the table plane across it: the jaws close along this.
    width: extent of the points along closing_axis, metres (the opening the jaws need).
    top_z: highest point, metres (where the approach from above meets the object).
    """

    track_id: int
    centroid: np.ndarray
    principal_axis: np.ndarray
    closing_axis: np.ndarray
    width: float
    top_z: float
    num_points: int

    def describe(self) -> str:
        x, y, z = self.centroid
        angle = np.degrees(np.arctan2(self.principal_axis[1], self.principal_axis[0]))
        return (f"object {self.track_id:3d}: centroid ({x:+.3f}, {y:+.3f}, {z:+.3f}) m, axis {angle:+6.1f} deg, "
                f"width {self.width * 1000:5.1f} mm, top {self.top_z * 1000:5.1f} mm, {self.num_points} points")


def grasp_candidate(track_id: int, points: np.ndarray) -> GraspCandidate:
    """points: (N, 3) metres of one object, N >= 1; z is up (the rig's world frame)."""
    centroid = points.mean(axis=0)
    footprint = points[:, :2] - centroid[:2]
    if len(points) >= 2:
        # eigh sorts eigenvalues ascending: the last eigenvector is the long side
        _, vectors = np.linalg.eigh(footprint.T @ footprint / len(points))
        long_side = vectors[:, 1]
    else:
        long_side = np.array([1.0, 0.0])
    principal = np.array([long_side[0], long_side[1], 0.0])
    closing = np.array([-long_side[1], long_side[0], 0.0])
    across = footprint @ closing[:2]
    return GraspCandidate(track_id, centroid, principal, closing, float(np.ptp(across)), float(points[:, 2].max()), len(points))


def grasp_candidates(cloud: messages.CloudPoints) -> list[GraspCandidate]:
    """One candidate per object id in the cloud, in id order."""
    return [grasp_candidate(int(track_id), cloud.of_object(track_id).points.astype(np.float64))
            for track_id in np.unique(cloud.object_ids)]


class GraspClient:
    """Subscribes to the node's PointCloud2 and hands each frame set's candidates to `on_grasps`
    (default: print them)."""

    def __init__(self, transport: Transport, topic: str = NodeParams().cloud_topic,
                 on_grasps: Callable[[int, list[GraspCandidate]], None] | None = None) -> None:
        self.on_grasps = on_grasps or self.print_grasps
        transport.subscribe(topic, messages.POINT_CLOUD2, QosSettings(), self._on_cloud)

    def _on_cloud(self, message: Any) -> None:
        cloud = messages.decode_point_cloud(message)
        self.on_grasps(cloud.stamp_ns, grasp_candidates(cloud))

    @staticmethod
    def print_grasps(stamp_ns: int, candidates: list[GraspCandidate]) -> None:
        print(f"[grasp client] stamp {stamp_ns}: {len(candidates)} object(s)")
        for candidate in candidates:
            print("    " + candidate.describe())
        sys.stdout.flush()


def main(argv: list[str] | None = None) -> int:
    from slotlifter_node.transport.zenoh import ZenohTransport

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--connect", default="tcp/127.0.0.1:7447", help="Zenoh endpoint of the node's session")
    parser.add_argument("--topic", default=NodeParams().cloud_topic)
    args = parser.parse_args(argv)
    transport = ZenohTransport("slotlifter_grasp_client", listen=(), connect=(args.connect,))
    GraspClient(transport, args.topic)
    try:
        threading.Event().wait()
    except KeyboardInterrupt:
        pass
    finally:
        transport.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
