"""Shared pieces for the node's tests (unit/node, integration/test_node_*, ros/test_ros2_*).

The model is a real SlotLifter, freshly initialised from a deliberately tiny variant of the
tabletop preset so that inference takes well under a second on one core; node behaviour
(accounting, stamps, back-pressure, wire formats) does not depend on what it has learned.
Frame sets come from the real live simulated rig, rendered small.
"""

from __future__ import annotations

import itertools
import socket
import time
from pathlib import Path

import numpy as np

from slotlifter_node.cpu_runtime import configure_cpu_runtime
from slotlifter_node.frames import FrameSet, SceneObjects
from slotlifter_node.geometry.rig import Rig, load_rig
from slotlifter_node.node.params import NodeParams

REPO = Path(__file__).resolve().parents[1]
RIG_FILE = REPO / "calibration" / "rigs" / "sim-tabletop-4cam.yaml"
TINY_OVERRIDES = {
    "model": {
        "sampling": {"num_points": 8},
        "slot_attention": {"num_slots": 4, "slot_dim": 32},
        "encoder": {"feature_dim": 16, "stem_width": 8, "stage_widths": [8, 16, 16], "stage_blocks": [1, 1, 1]},
    },
    "data": {"image_size": [32, 32], "target_size": None},
}
RENDER_SIZE = 16
IMAGE_WIDTH = 64


def tiny_model(seed: int = 0):
    import torch

    from slotlifter_node.model.presets import load_preset
    from slotlifter_node.model.slotlifter import SlotLifter

    torch.manual_seed(seed)
    preset = load_preset("tabletop-small", TINY_OVERRIDES)
    return SlotLifter(preset.model), preset


def write_tiny_checkpoint(path: Path) -> Path:
    from slotlifter_node.training.checkpoint import save_checkpoint

    model, preset = tiny_model()
    return save_checkpoint(path, model, preset, step=0)


def tiny_pipeline(rig: Rig):
    import torch

    from slotlifter_node.perception.pipeline import Perception, PerceptionConfig

    configure_cpu_runtime()
    torch.set_num_threads(1)
    model, preset = tiny_model()
    return Perception(model, preset, PerceptionConfig(render_size=(RENDER_SIZE, RENDER_SIZE)), rig)


def node_params(checkpoint: Path | str = "unused.pt", **overrides) -> NodeParams:
    values = dict(rig_file=str(RIG_FILE), checkpoint=str(checkpoint), render_size=RENDER_SIZE, inference_threads=1)
    return NodeParams(**{**values, **overrides})


def sim_rig() -> Rig:
    return load_rig(RIG_FILE)


def live_frame_sets(count: int, seed: int = 0, rate_hz: float = 30.0, with_depth: bool = False) -> tuple[list[FrameSet], object]:
    """`count` frame sets of the live simulated rig (not real time) and the rig object (ground truth)."""
    from slotlifter_sim.live import LiveRigConfig, LiveSimRig

    live = LiveSimRig(sim_rig(), LiveRigConfig(rate_hz=rate_hz, width=IMAGE_WIDTH, realtime=False, with_depth=with_depth, seed=seed))
    return list(itertools.islice(live, count)), live


class SlowPipeline:
    """Wraps the real pipeline and makes every call take at least `seconds` (a slow model);
    `durations` keeps how long each call really took."""

    def __init__(self, pipeline, seconds: float) -> None:
        self.pipeline, self.seconds = pipeline, seconds
        self.durations: list[float] = []

    def process(self, frame_set: FrameSet) -> SceneObjects:
        start = time.monotonic()
        result = self.pipeline.process(frame_set)
        time.sleep(max(0.0, self.seconds - (time.monotonic() - start)))
        self.durations.append(time.monotonic() - start)
        return result


class RecordingPipeline:
    """Wraps the real pipeline and keeps what it was given and what it returned, by frame-set sequence."""

    def __init__(self, pipeline) -> None:
        self.pipeline = pipeline
        self.inputs: dict[int, FrameSet] = {}
        self.results: dict[int, SceneObjects] = {}

    def process(self, frame_set: FrameSet) -> SceneObjects:
        self.inputs[frame_set.sequence] = frame_set
        result = self.pipeline.process(frame_set)
        self.results[frame_set.sequence] = result
        return result


def assert_same_points(decoded_points: np.ndarray, expected_points: np.ndarray) -> None:
    np.testing.assert_array_equal(decoded_points, np.asarray(expected_points, dtype=np.float32).reshape(-1, 3))


def free_port() -> int:
    """A TCP port on loopback that nothing listens on right now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]
