"""From parameters to the pieces a node runs: the rig and the perception pipeline.

Every transport and the CLI go through `load_node`, so that a missing rig file, an unknown
camera or a checkpoint that is absent or does not fit stops start-up with one clear message.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING

from slotlifter_node.cpu_runtime import configure_cpu_runtime
from slotlifter_node.geometry.rig import Rig, RigFileError, load_rig
from slotlifter_node.node.params import NodeParams

if TYPE_CHECKING:
    from slotlifter_node.perception.pipeline import Perception  # imports torch


class NodeSetupError(RuntimeError):
    """The node cannot start: names the parameter and the file at fault."""


def load_node(params: NodeParams) -> tuple[Rig, "Perception"]:
    rig = load_node_rig(params)
    return rig, load_pipeline(params, rig)


def load_node_rig(params: NodeParams) -> Rig:
    try:
        rig = load_rig(params.rig_file)
    except RigFileError as error:
        raise NodeSetupError(f"parameter 'rig_file': {error}") from None
    try:
        return rig.subset(params.camera_names) if params.camera_names else rig
    except KeyError as error:
        raise NodeSetupError(f"parameter 'camera_names': {error.args[0]}") from None


def load_pipeline(params: NodeParams, rig: Rig) -> "Perception":
    """The perception pipeline with the checkpoint's model, for this rig."""
    import torch

    from slotlifter_node.perception.mask_refinement import MaskRefinement
    from slotlifter_node.perception.pipeline import Perception, PerceptionConfig
    from slotlifter_node.perception.surface_masks import SurfaceMasks
    from slotlifter_node.training.checkpoint import CheckpointError, load_checkpoint

    checkpoint = Path(params.checkpoint)
    if not checkpoint.is_file():
        raise NodeSetupError(f"parameter 'checkpoint': {checkpoint} does not exist (train one with `slotlifter train`, "
                             "or point 'checkpoint' / --checkpoint at a .pt file)")
    if params.device == "cpu":
        configure_cpu_runtime()
    if params.inference_threads:
        torch.set_num_threads(params.inference_threads)
    try:
        model, preset, _ = load_checkpoint(checkpoint, params.device)
    except CheckpointError as error:
        raise NodeSetupError(f"parameter 'checkpoint': {error}") from None
    config = PerceptionConfig(precision=params.precision, use_measured_depth=params.use_measured_depth, depth_segments=params.depth_segments,
                              mask_refinement=MaskRefinement() if params.refine_masks else None,
                              surface_masks=SurfaceMasks() if params.surface_masks else None)
    config = dataclasses.replace(config, surface_sampling=dataclasses.replace(config.surface_sampling, fine_points=params.fine_points or None))
    if params.render_size:
        config = dataclasses.replace(config, render_size=(params.render_size,) * 2)
    return Perception(model, preset, config, rig)
