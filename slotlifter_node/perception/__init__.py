"""Frame sets in, per-object masks, metric clouds, boxes and track ids out (no transport code).

Entry point: `Perception(model, preset, config, rig).process(frame_set) -> SceneObjects`;
`ClusteringBaseline` is the RANSAC + DBSCAN comparison on depth.
"""

from slotlifter_node.perception.inputs import PerceptionInputError
from slotlifter_node.perception.pipeline import Perception, PerceptionConfig

__all__ = ["Perception", "PerceptionConfig", "PerceptionInputError"]
