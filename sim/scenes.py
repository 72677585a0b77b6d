"""Tabletop scenes from a seed: a table plane and 2-7 objects resting on it, at robot scale.

World frame: z up, the table top is the plane z = 0, metres. Objects are trimesh primitives and
two composites (a mug, an L-shape), 4 to 15 cm across, upright or lying, placed without
interpenetration (fcl via trimesh's CollisionManager). Some objects are pushed until they
touch a neighbour: touching objects are where geometry-only segmentation fails.
The same seed gives the same scene, bit for bit (one numpy Generator drives every choice).
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass, replace

import numpy as np
import trimesh

from slotlifter_node.data.format import ObjectRecord
from slotlifter_sim.config import SHAPES, SceneConfig


@dataclass(frozen=True, eq=False)
class TexturedPlane:
    """A rectangle with an image on it (the table, a calibration board).

    plane_to_world: (4, 4); the plane spans x in [-w/2, w/2], y in [-h/2, h/2] at z = 0 of it.
    size: (w, h) metres.
    texture: (Ht, Wt, 3) uint8; texture columns run along +x and rows along +y, as in OpenCV's
        board frame (a camera with the plane's axes, behind its -z side, sees it unmirrored).
    Planes are two-sided.
    """

    plane_to_world: np.ndarray
    size: tuple[float, float]
    texture: np.ndarray


@dataclass(frozen=True, eq=False)
class SceneObject:
    """object_id: instance id (1..n); mesh: in the object frame; pose: (4, 4) object_to_world."""

    object_id: int
    shape: str
    params: dict[str, float]
    color: tuple[float, float, float]
    mesh: trimesh.Trimesh
    pose: np.ndarray

    def world_mesh(self) -> trimesh.Trimesh:
        return self.mesh.copy().apply_transform(self.pose)

    def to_record(self) -> ObjectRecord:
        """The ground truth as the data set format stores it."""
        vertices, faces = np.asarray(self.mesh.vertices, np.float32), np.asarray(self.mesh.faces, np.int32)
        return ObjectRecord(self.object_id, self.shape, dict(self.params), self.color, self.pose, vertices, faces)


@dataclass(frozen=True)
class Lighting:
    """One directional light plus ambient; to_light: (3,) unit vector towards the light."""

    to_light: tuple[float, float, float]
    ambient: float
    specular: float  # strength of a Blinn-Phong highlight, 0 = matte


@dataclass(frozen=True, eq=False)
class Scene:
    seed: int
    objects: tuple[SceneObject, ...]
    planes: tuple[TexturedPlane, ...]
    lighting: Lighting
    background_color: tuple[float, float, float]


def make_scene(seed: int, config: SceneConfig = SceneConfig()) -> Scene:
    """The tabletop scene of one seed."""
    rng = np.random.default_rng(seed)
    table = TexturedPlane(np.eye(4), (config.table_size, config.table_size), _table_texture(rng, config))
    count = int(rng.integers(config.min_objects, config.max_objects + 1))
    objects = _place_objects(rng, config, count)
    return Scene(seed, objects, (table,), _random_lighting(rng), _random_color(rng, saturation=(0.0, 0.3), value=(0.15, 0.6)))


def make_object_mesh(shape: str, rng: np.random.Generator, config: SceneConfig) -> tuple[trimesh.Trimesh, dict[str, float]]:
    """A mesh of `shape` in its own frame (centred, axis along z) and its size parameters."""
    size = float(rng.uniform(config.min_size, config.max_size))
    fraction = lambda low, high: float(rng.uniform(low, high))  # noqa: E731 - a ratio of `size`
    if shape == "box":
        params = {"x": size, "y": size * fraction(0.35, 1.0), "z": size * fraction(0.35, 1.0)}
        mesh = trimesh.creation.box(extents=(params["x"], params["y"], params["z"]))
    elif shape == "cylinder":
        params = {"radius": size / 2 * fraction(0.4, 1.0), "height": size * fraction(0.5, 1.0)}
        mesh = trimesh.creation.cylinder(params["radius"], params["height"], sections=32)
    elif shape == "sphere":
        params = {"radius": size / 2}
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=params["radius"])
    elif shape == "capsule":
        radius = size / 2 * fraction(0.25, 0.45)
        params = {"radius": radius, "height": size - 2 * radius}
        mesh = trimesh.creation.capsule(height=params["height"], radius=radius, count=[24, 12])
    elif shape == "cone":
        params = {"radius": size / 2 * fraction(0.5, 1.0), "height": size * fraction(0.6, 1.0)}
        mesh = trimesh.creation.cone(params["radius"], params["height"], sections=32)
        mesh.apply_translation([0, 0, -params["height"] / 2])
    elif shape == "torus":
        minor = size / 2 * fraction(0.15, 0.3)
        params = {"major_radius": size / 2 - minor, "minor_radius": minor}
        mesh = trimesh.creation.torus(params["major_radius"], minor, major_sections=32, minor_sections=12)
    elif shape == "mug":
        mesh, params = _mug(size, fraction)
    elif shape == "l_shape":
        mesh, params = _l_shape(size, fraction)
    else:
        raise ValueError(f"unknown shape {shape!r}, expected one of {SHAPES}")
    return mesh, params


def _mug(size: float, fraction) -> tuple[trimesh.Trimesh, dict[str, float]]:
    """A cylinder body with a ring handle on its side (the handle half sunk into the body)."""
    height = size * fraction(0.6, 1.0)
    radius = min(size * fraction(0.25, 0.35), size / 2 - 0.01)
    handle_minor = max(0.004, radius * 0.15)
    handle_major = height * 0.28
    body = trimesh.creation.cylinder(radius, height, sections=32)
    handle = trimesh.creation.torus(handle_major, handle_minor, major_sections=24, minor_sections=8)
    handle.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    handle.apply_translation([radius, 0, 0])
    mesh = trimesh.util.concatenate([body, handle])
    # the handle sticks out: shrink the whole mug so that its largest extent is `size`
    scale = min(1.0, size / float(np.max(mesh.extents)))
    mesh.apply_scale(scale)
    params = {"radius": radius, "height": height, "handle_radius": handle_major, "handle_thickness": handle_minor}
    return mesh, {name: value * scale for name, value in params.items()}


def _l_shape(size: float, fraction) -> tuple[trimesh.Trimesh, dict[str, float]]:
    """Two bars at a right angle, lying flat: like a bracket or an angle profile."""
    thickness = size * fraction(0.15, 0.3)
    width = size * fraction(0.2, 0.4)
    short = (size - width) * fraction(0.4, 1.0)
    long_bar = trimesh.creation.box(extents=(size, width, thickness))
    short_bar = trimesh.creation.box(extents=(width, short, thickness))
    short_bar.apply_translation([size / 2 - width / 2, (short + width) / 2, 0])
    params = {"length": size, "width": width, "short_length": short + width, "thickness": thickness}
    mesh = trimesh.util.concatenate([long_bar, short_bar])
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    return mesh, params


def _resting_rotation(shape: str, params: dict[str, float], rng: np.random.Generator, config: SceneConfig) -> np.ndarray:
    """(4, 4) orientation in which the shape rests stably on the table, with a random yaw."""
    tilt = np.eye(4)
    lying = rng.random() < config.lying_probability
    if shape in ("cylinder", "capsule", "mug") and lying:
        tilt = trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0])
    elif shape == "cone" and lying:
        # a lying cone rests on a side line: its axis tilts by 90 deg minus the half-angle
        half_angle = np.arctan2(params["radius"], params["height"])
        tilt = trimesh.transformations.rotation_matrix(np.pi / 2 - half_angle, [1, 0, 0])
    elif shape == "box":
        axes = [[0, 0, 1], [1, 0, 0], [0, 1, 0]][int(rng.integers(3))]
        tilt = trimesh.transformations.rotation_matrix(np.pi / 2, axes)
    elif shape == "l_shape" and lying:
        tilt = trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0])
    yaw = trimesh.transformations.rotation_matrix(float(rng.uniform(0, 2 * np.pi)), [0, 0, 1])
    return yaw @ tilt


def _place_objects(rng: np.random.Generator, config: SceneConfig, count: int) -> tuple[SceneObject, ...]:
    placed: list[SceneObject] = []
    for _ in range(count):
        obj = place_new_object(rng, config, len(placed) + 1, placed)
        if obj is not None:
            placed.append(obj)
    return tuple(placed)


def place_new_object(rng: np.random.Generator, config: SceneConfig, object_id: int, others: list[SceneObject]) -> SceneObject | None:
    """A random object resting on the table clear of `others`, or None if it found no room."""
    shape = SHAPES[int(rng.integers(len(SHAPES)))]
    mesh, params = make_object_mesh(shape, rng, config)
    pose = _find_free_pose(rng, config, mesh, _resting_orientation(shape, params, mesh, rng, config), others)
    if pose is None:
        return None
    return SceneObject(object_id, shape, params, _random_color(rng), mesh, pose)


def move_object(rng: np.random.Generator, config: SceneConfig, obj: SceneObject, others: list[SceneObject]) -> SceneObject | None:
    """`obj` put down elsewhere (new place, new resting orientation), or None if no room."""
    pose = _find_free_pose(rng, config, obj.mesh, _resting_orientation(obj.shape, obj.params, obj.mesh, rng, config), others)
    return None if pose is None else replace(obj, pose=pose)


def _resting_orientation(shape: str, params: dict[str, float], mesh: trimesh.Trimesh, rng, config: SceneConfig) -> np.ndarray:
    """(4, 4) resting rotation, lifted so that the lowest vertex touches the table top."""
    orientation = _resting_rotation(shape, params, rng, config)
    orientation[2, 3] = -float((mesh.vertices @ orientation[:3, :3].T)[:, 2].min())
    return orientation


def _collision_manager(objects: list[SceneObject]) -> trimesh.collision.CollisionManager:
    manager = trimesh.collision.CollisionManager()
    for obj in objects:
        manager.add_object(str(obj.object_id), obj.mesh, transform=obj.pose)
    return manager


def _find_free_pose(rng, config: SceneConfig, mesh, orientation: np.ndarray, placed: list[SceneObject], attempts: int = 60) -> np.ndarray | None:
    manager = _collision_manager(placed)
    footprint = float(np.linalg.norm((mesh.vertices @ orientation[:3, :3].T)[:, :2], axis=1).max())
    limit = config.placement_half_extent - footprint
    for _ in range(attempts):
        pose = orientation.copy()
        if placed and rng.random() < config.touch_probability:
            pose = _pushed_against(rng, manager, mesh, orientation, placed[int(rng.integers(len(placed)))], footprint)
            if pose is None or np.abs(pose[:2, 3]).max() > max(limit, 0.0):
                continue
        else:
            pose[:2, 3] = rng.uniform(-max(limit, 0.0), max(limit, 0.0), size=2)
        if not placed or not manager.in_collision_single(mesh, transform=pose):
            return pose
    return None


def _pushed_against(rng, manager, mesh, orientation: np.ndarray, neighbour: SceneObject, footprint: float) -> np.ndarray | None:
    """A pose just touching `neighbour` (gap < 0.1 mm), approached from a random direction."""
    direction = rng.normal(size=2)
    direction /= np.linalg.norm(direction)
    neighbour_radius = float(np.linalg.norm(neighbour.world_mesh().vertices[:, :2] - neighbour.pose[:2, 3], axis=1).max())
    centre = neighbour.pose[:2, 3]

    def pose_at(offset: float) -> np.ndarray:
        pose = orientation.copy()
        pose[:2, 3] = centre + direction * offset
        return pose

    free, colliding = footprint + neighbour_radius + 0.01, 0.0
    if manager.in_collision_single(mesh, transform=pose_at(free)) or not manager.in_collision_single(mesh, transform=pose_at(colliding)):
        return None
    while free - colliding > 1e-4:
        middle = (free + colliding) / 2
        if manager.in_collision_single(mesh, transform=pose_at(middle)):
            colliding = middle
        else:
            free = middle
    return pose_at(free)


def _random_lighting(rng: np.random.Generator) -> Lighting:
    azimuth, elevation = rng.uniform(0, 2 * np.pi), rng.uniform(np.radians(40), np.radians(80))
    to_light = (np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation))
    specular = float(rng.uniform(0.0, 0.3)) if rng.random() < 0.5 else 0.0
    return Lighting(tuple(float(v) for v in to_light), float(rng.uniform(0.25, 0.4)), specular)


def _random_color(rng: np.random.Generator, saturation=(0.45, 1.0), value=(0.35, 1.0)) -> tuple[float, float, float]:
    rgb = colorsys.hsv_to_rgb(float(rng.random()), float(rng.uniform(*saturation)), float(rng.uniform(*value)))
    return tuple(float(c) for c in rgb)


def _table_texture(rng: np.random.Generator, config: SceneConfig, resolution: int = 256) -> np.ndarray:
    """(resolution, resolution, 3) uint8: a plain colour, or a wood-like grain or tiles."""
    base = np.array(_random_color(rng, saturation=(0.05, 0.5), value=(0.35, 0.85)))
    if rng.random() >= config.textured_table_probability:
        return np.broadcast_to(np.round(base * 255).astype(np.uint8), (resolution, resolution, 3)).copy()
    u, v = np.meshgrid(np.linspace(0, 1, resolution), np.linspace(0, 1, resolution))
    if rng.random() < 0.5:
        frequency, phase = rng.uniform(6, 20), rng.uniform(0, 2 * np.pi)
        wobble = 0.02 * np.sin(2 * np.pi * rng.uniform(2, 6) * v + phase)
        pattern = 0.5 + 0.5 * np.sin(2 * np.pi * frequency * (u + wobble))
    else:
        tiles = int(rng.integers(3, 9))
        pattern = ((np.floor(u * tiles) + np.floor(v * tiles)) % 2).astype(np.float64)
    contrast = rng.uniform(0.1, 0.3)
    shade = (1 - contrast) + contrast * pattern
    return np.round(np.clip(base * shade[..., None], 0, 1) * 255).astype(np.uint8)
