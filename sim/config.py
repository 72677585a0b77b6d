"""Settings of the simulator, in one light module (dataclasses only, so the CLI can derive its
flags and defaults from them without importing trimesh or Embree)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

SHAPES = ("box", "cylinder", "sphere", "capsule", "cone", "torus", "mug", "l_shape")


@dataclass(frozen=True)
class SceneConfig:
    """How scenes are drawn."""

    min_objects: int = 2  # fewer only if an object finds no free place in 60 tries
    max_objects: int = 7
    min_size: float = 0.04  # metres, the largest dimension of an object
    max_size: float = 0.15
    placement_half_extent: float = 0.25  # object centres within +-this (m) of the table centre
    table_size: float = 1.2  # metres, square
    touch_probability: float = 0.35  # chance that an object is pushed against another one
    textured_table_probability: float = 0.5
    lying_probability: float = 0.35

    def __post_init__(self) -> None:
        if not 1 <= self.min_objects <= self.max_objects <= 254:
            raise ValueError(f"SceneConfig: need 1 <= min_objects <= max_objects <= 254, got {self.min_objects}, {self.max_objects}")
        if not 0 < self.min_size <= self.max_size:
            raise ValueError(f"SceneConfig: need 0 < min_size <= max_size, got {self.min_size}, {self.max_size}")


@dataclass(frozen=True)
class RigJitter:
    """Ranges of the per-scene rig randomisation (angles in degrees, lengths in metres)."""

    azimuth_jitter_deg: float = 12.0  # per camera, on top of the random turn of the whole rig
    elevation_jitter_deg: float = 10.0
    elevation_range_deg: tuple[float, float] = (25.0, 65.0)  # jittered elevations are clipped here
    distance_range: tuple[float, float] = (0.5, 1.0)
    focal_scale: float = 0.2  # focal lengths times U(1 - s, 1 + s)
    principal_shift: float = 0.03  # principal point moves by up to this fraction of the image size
    target_jitter: float = 0.03  # cameras aim at a point this far (m) around the workspace centre


@dataclass(frozen=True)
class NovelViews:
    """Where novel (evaluation) views are drawn: the upper hemisphere around the table."""

    elevation_range_deg: tuple[float, float] = (20.0, 75.0)
    distance_range: tuple[float, float] = (0.5, 1.0)


@dataclass(frozen=True)
class RenderSettings:
    supersample: int = 1  # s: s x s colour rays per pixel, averaged (depth/ids from the centre ray)
    shadows: bool = True
    specular: bool = True  # use the scene's highlight strength; False renders matte


@dataclass(frozen=True)
class GenerateConfig:
    """Everything that determines a data set's content (`workers` only changes the speed)."""

    rig_path: str
    scenes: int
    size: int  # image width in pixels; the height keeps the rig's aspect ratio
    seed: int = 0
    views_per_scene: tuple[int, int] = (4, 4)  # (min, max) source views; drawn per scene
    novel_views: int = 4
    rig_jitter: bool = True
    val_scenes: int | None = None  # None: 1/12 of the scenes (at least 1 from 3 scenes up)
    test_scenes: int | None = None
    scene: SceneConfig = field(default_factory=SceneConfig)
    jitter: RigJitter = field(default_factory=RigJitter)
    novel: NovelViews = field(default_factory=NovelViews)
    render: RenderSettings = field(default_factory=RenderSettings)
    workers: int = 2

    def __post_init__(self) -> None:
        low, high = self.views_per_scene
        if not 1 <= low <= high:
            raise ValueError(f"views_per_scene: need 1 <= min <= max, got {self.views_per_scene}")
        if self.scenes < 1 or self.size < 1 or self.novel_views < 0:
            raise ValueError(f"need scenes >= 1, size >= 1 and novel_views >= 0, got {self.scenes}, {self.size}, {self.novel_views}")

    def settings(self) -> dict:
        """The settings recorded in dataset.yaml and compared on resumption."""
        settings = asdict(self)
        del settings["workers"]
        settings["views_per_scene"] = list(self.views_per_scene)
        return _plain(settings)


def _plain(value):
    """Tuples -> lists, so settings compare equal after a YAML round trip."""
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    return value
