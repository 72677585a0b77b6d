"""Rendering the encoded scene back into each source camera, at a low resolution.

All cameras' rays go through the model in one batch (chunked), confined to the scene box:
outside it there is nothing to find, so the model's fixed number of samples per ray is spent
where the objects and the table are, and rays that miss the box are not rendered at all.
Optionally (`SurfaceSampling`) a cheap coarse pass looks first. With `background_skip` the
full-resolution pass renders only where an object is near: on a tabletop most pixels see
nothing but table, and the coarse pass has already said so. With `fine_points` it also samples
only near the coarse surfaces, with far fewer points per ray - which changes the masks, as the
decoder's along-ray attention and convolution then see another ray than in training.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np
import torch

from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.scene_box import SceneBox
from slotlifter_node.perception.depth import axis_cosines
from slotlifter_node.perception.surface_masks import SurfaceRenderer
from slotlifter_node.types import Rays, SceneEncoding


@dataclass(frozen=True)
class RayInterval:
    """Where along the rays samples go, model units."""

    near: float
    """Ray start (the preset's `data.near`)."""
    far: float
    """Ray end (the preset's `data.far`)."""
    box_half_extent: float | None
    """Clip rays to the cube [-b, b]^3 of model units; None renders [near, far] whole."""


@dataclass(frozen=True, eq=False)
class ViewRender:
    """What the model says about one camera, at that camera's (render) resolution.

    camera: the pinhole render camera (h x w).
    distance: (h, w) metres from the camera centre to the surface along each pixel's ray;
        NaN where the ray missed the box or hit nothing.
    opacity: (h, w) in [0, 1]; 0 where not rendered.
    slot_probs: (h, w, K) per slot (0 = background), sums to 1.
    """

    camera: Camera
    distance: np.ndarray
    opacity: np.ndarray
    slot_probs: np.ndarray


@dataclass(frozen=True)
class SurfaceSampling:
    """Two passes instead of one: a coarse pass at 1/`coarse_factor` of the render resolution,
    with the model's own samples per ray, finds where the surfaces and the table are; the
    full-resolution pass then skips what is surely table (`background_skip`) and, with
    `fine_points`, spends only that many samples per ray, within `window` of the surfaces."""

    fine_points: int | None = None
    """Samples per ray of the full-resolution pass, near the coarse surfaces; None = the model's
    own samples along the whole ray, as in one pass (the masks stay those of one pass)."""
    coarse_factor: int = 4
    """The coarse pass renders (h / this) x (w / this) pixels per camera, but see `min_coarse_size`."""
    min_coarse_size: int = 16
    """... and at least this many pixels across (or the whole resolution, if smaller): objects
    narrower than the coarse rays' spacing can fall between them and be skipped. 16 is what was
    validated (64x64 renders); at 32x32 an 8x8 coarse pass cut mask IoU from 0.352 to 0.334
    (`benchmarks/perception_quality.py --render-size 32`, run before this setting existed)."""
    window: float = 0.15
    """With `fine_points`: model units before the nearest and beyond the farthest surface of a
    pixel's coarse neighbourhood."""
    min_opacity: float = 0.02
    """Pixels whose coarse neighbourhood stays below this opacity are empty and not rendered again."""
    background_skip: float | None = None
    """Pixels where the coarse pass's background probability (bilinearly upsampled) is at least
    this, at the pixel and its neighbours, keep the coarse pass's values and are not rendered
    again; None renders them all. At 0.5 or more the background is the upsampled label there."""

    def __post_init__(self) -> None:
        if (self.fine_points is not None and self.fine_points < 1) or self.coarse_factor < 1 or self.min_coarse_size < 1:
            raise ValueError("SurfaceSampling: fine_points, coarse_factor and min_coarse_size must be >= 1, "
                             f"got {self.fine_points}, {self.coarse_factor}, {self.min_coarse_size}")
        if self.fine_points is None and self.background_skip is None:
            raise ValueError("SurfaceSampling: with neither fine_points nor background_skip the second pass renders "
                             "every ray in full, so the coarse pass is wasted; use surface_sampling=None for one pass")
        if self.window < 0 or not 0.0 <= self.min_opacity <= 1.0:
            raise ValueError(f"SurfaceSampling: need window >= 0 and min_opacity in [0, 1], got {self.window}, {self.min_opacity}")
        if self.background_skip is not None and not 0.0 <= self.background_skip <= 1.0:
            raise ValueError(f"SurfaceSampling.background_skip must be in [0, 1] or None, got {self.background_skip}")


@torch.inference_mode()
def render_views(
    model,
    encoding: SceneEncoding,
    cameras: list[Camera],
    scene_box: SceneBox,
    interval: RayInterval,
    chunk_size: int,
) -> list[ViewRender]:
    """Depth, opacity and slot probabilities at every pixel of every camera (one model batch)."""
    origins, directions, near, far = _camera_rays(cameras, scene_box, interval)
    surface, opacity, slot_probs = _render(model, encoding, origins, directions, near, far, chunk_size)
    return _split_per_camera(cameras, scene_box.distance_to_world(surface), opacity, slot_probs)


@torch.inference_mode()
def render_views_surface_guided(
    model,
    fine_model,
    encoding: SceneEncoding,
    cameras: list[Camera],
    scene_box: SceneBox,
    interval: RayInterval,
    chunk_size: int,
    sampling: SurfaceSampling,
) -> list[ViewRender]:
    """`render_views` in two passes (see `SurfaceSampling`); fine_model samples `fine_points` per
    ray (`model` itself when fine_points is None)."""
    coarse_cameras = [c.resized(*(_coarse_size(size, sampling) for size in (c.width, c.height))) for c in cameras]
    coarse = _render(model, encoding, *_camera_rays(coarse_cameras, scene_box, interval), chunk_size)
    coarse_views = _split_flat(coarse_cameras, *coarse)  # surface, opacity, slot_probs
    windows = [_fine_window(view[:2], camera, sampling) for view, camera in zip(coarse_views, cameras)]
    origins, directions, near, far = _camera_rays(cameras, scene_box, interval)
    window_near = np.concatenate([w[0] for w in windows])
    window_far = np.concatenate([w[1] for w in windows])
    near, far = np.maximum(near, window_near), np.minimum(far, window_far)
    settled = np.zeros(len(near), dtype=bool)
    if sampling.background_skip is not None:
        settled = np.concatenate([_settled_background(view[2], camera, sampling.background_skip) for view, camera in zip(coarse_views, cameras)])
        far = np.where(settled, -np.inf, far)  # an empty interval: not rendered again
    surface, opacity, slot_probs = _render(fine_model, encoding, origins, directions, near, far, chunk_size)
    if settled.any():
        upsampled = [np.concatenate(arrays) for arrays in zip(*map(_upsampled, coarse_views, coarse_cameras, cameras))]
        for fine, coarse_value in zip((surface, opacity, slot_probs), upsampled):
            fine[settled] = coarse_value[settled]
    return _split_per_camera(cameras, scene_box.distance_to_world(surface), opacity, slot_probs)


@torch.inference_mode()
def with_slots_at_surfaces(
    renderer: SurfaceRenderer, encoding: SceneEncoding, renders: list[ViewRender], distances: list[np.ndarray | None], scene_box: SceneBox, chunk_size: int
) -> list[ViewRender]:
    """`renders` with their slot probabilities read on the segment around the surface each camera
    measured (`perception.surface_masks`). distances: per render, (h, w) metres along each pixel's
    ray to that surface (NaN = none; `depth.measured_ray_distance`), None for a camera without depth."""
    updated = []
    for render, distance in zip(renders, distances):
        if distance is not None:
            origins, directions = render.camera.pixel_rays()
            distance = distance.reshape(-1)
            own = render.slot_probs.reshape(len(distance), -1)
            probs = renderer.slot_probabilities(
                encoding, *(torch.as_tensor(a, dtype=torch.float32) for a in (scene_box.points_to_model(origins), directions, scene_box.distance_to_model(distance))),
                torch.as_tensor(np.isfinite(distance)), torch.as_tensor(own), chunk_size,
            )
            render = replace(render, slot_probs=probs.float().numpy().reshape(render.slot_probs.shape))
        updated.append(render)
    return updated


def _coarse_size(size: int, sampling: SurfaceSampling) -> int:
    """Pixels across the coarse pass for `size` pixels across the full resolution."""
    return min(size, max(size // sampling.coarse_factor, sampling.min_coarse_size))


def _settled_background(slot_probs: np.ndarray, camera: Camera, threshold: float) -> np.ndarray:
    """(h*w,) bool per full-resolution pixel: every coarse ray less than one coarse pixel away
    (the up to four that bilinear upsampling reads for it) is background with probability >=
    threshold. An object none of them saw cannot reach the pixel - it would have to fit between
    them - so a finer look cannot find one there."""
    background = slot_probs[..., 0]
    rows = _bilinear_support(camera.height, background.shape[0])
    cols = _bilinear_support(camera.width, background.shape[1])
    settled = np.minimum.reduce([background[np.ix_(r, c)] for r in rows for c in cols]) >= threshold
    # beyond the outermost coarse pixel centres the upsampled depth would be extrapolated: render those
    border_rows = camera.height // (2 * background.shape[0]) + 1
    border_cols = camera.width // (2 * background.shape[1]) + 1
    settled[:border_rows], settled[-border_rows:], settled[:, :border_cols], settled[:, -border_cols:] = False, False, False, False
    return settled.reshape(-1)


def _bilinear_support(size: int, coarse_size: int) -> tuple[np.ndarray, np.ndarray]:
    """For each of `size` pixels, the indices of the two coarse pixels whose centres bracket it
    (the same one twice beyond the outermost centres), as cv2's INTER_LINEAR resize reads them."""
    position = (np.arange(size) + 0.5) * coarse_size / size - 0.5
    low = np.floor(position).astype(int)
    return np.clip(low, 0, coarse_size - 1), np.clip(low + 1, 0, coarse_size - 1)


def _upsampled(coarse_view: tuple[np.ndarray, ...], coarse_camera: Camera, camera: Camera) -> tuple[np.ndarray, ...]:
    """Coarse (h', w', ...) surface, opacity, slot_probs -> flat full-resolution (h*w, ...) arrays.

    Bilinear: a settled pixel's coarse neighbours are all background, so no object edge is
    blended in. The surface is interpolated as inverse z-depth, which is affine in the pixel
    coordinates on a plane, so table points land on the table; a missing surface stays missing.
    """
    size = (camera.width, camera.height)
    surface, opacity, slot_probs = coarse_view
    with np.errstate(divide="ignore"):
        inverse_z = 1.0 / (surface * axis_cosines(coarse_camera).reshape(surface.shape))
    inverse_z = cv2.resize(inverse_z.astype(np.float32), size, interpolation=cv2.INTER_LINEAR).reshape(-1)
    with np.errstate(divide="ignore"):
        fine_surface = 1.0 / (inverse_z * axis_cosines(camera))
    resized = [cv2.resize(array.astype(np.float32), size, interpolation=cv2.INTER_LINEAR) for array in (opacity, slot_probs)]
    return (fine_surface,) + tuple(array.reshape(camera.width * camera.height, *coarse.shape[2:]) for array, coarse in zip(resized, (opacity, slot_probs)))


def _fine_window(coarse: tuple[np.ndarray, np.ndarray], camera: Camera, sampling: SurfaceSampling) -> tuple[np.ndarray, np.ndarray]:
    """Per full-resolution pixel (h*w,): the ray interval around its 3x3 coarse neighbourhood's
    surfaces (the whole ray when `sampling.fine_points` is None).

    Empty neighbourhoods get an empty interval (near > far), so they are not rendered.
    """
    surface, opacity = coarse
    kernel = np.ones((3, 3), np.uint8)
    occupied = opacity >= sampling.min_opacity
    nearest = cv2.erode(np.where(occupied, surface, np.inf).astype(np.float32), kernel, borderType=cv2.BORDER_REPLICATE)
    farthest = cv2.dilate(np.where(occupied, surface, -np.inf).astype(np.float32), kernel, borderType=cv2.BORDER_REPLICATE)
    size = (camera.width, camera.height)
    nearest = cv2.resize(nearest, size, interpolation=cv2.INTER_NEAREST).reshape(-1)
    farthest = cv2.resize(farthest, size, interpolation=cv2.INTER_NEAREST).reshape(-1)
    if sampling.fine_points is None:
        empty = ~np.isfinite(nearest)
        return np.where(empty, np.inf, -np.inf), np.full(len(nearest), np.inf)
    return nearest - sampling.window, farthest + sampling.window


def _render(model, encoding: SceneEncoding, origins, directions, near, far, chunk_size: int):
    """Model output for rays (R,) with near < far; the others count as empty background.

    Returns surface distance (R,) model units (NaN = none), opacity (R,), slot_probs (R, K).
    """
    hit = far > near
    num_slots = encoding.slots.shape[1] - 1  # slot_probs leave out the empty slot
    opacity = np.zeros(len(hit), dtype=np.float32)
    slot_probs = np.zeros((len(hit), num_slots), dtype=np.float32)
    slot_probs[:, 0] = 1.0  # what is not rendered is background
    surface = np.full(len(hit), np.nan, dtype=np.float64)
    if hit.any():
        device = encoding.slots.device
        rays = Rays(*(batch_tensor(array[hit], device) for array in (origins, directions, near, far)))
        output = model.render_rays(encoding, rays, chunk_size=chunk_size, with_colour=False)
        opacity[hit] = output.opacity[0].float().cpu().numpy()
        slot_probs[hit] = output.slot_probs[0].float().cpu().numpy()
        surface[hit] = _surface_distance(output.depth[0].double().cpu().numpy(), opacity[hit], far[hit])
    return surface, opacity, slot_probs


def batch_tensor(array: np.ndarray, device: torch.device) -> torch.Tensor:
    """(R, ...) numpy -> [1, R, ...] float32 tensor."""
    return torch.as_tensor(array, dtype=torch.float32, device=device).unsqueeze(0)


def _surface_distance(expected_depth: np.ndarray, opacity: np.ndarray, far: np.ndarray) -> np.ndarray:
    """The model's depth counts the missing opacity at `far`; undo that to get the surface.

    (R,) model units. Rays with hardly any opacity have no surface: NaN.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        surface = (expected_depth - (1.0 - opacity) * far) / opacity
    return np.where(opacity > 1e-3, surface, np.nan)


def _camera_rays(cameras: list[Camera], scene_box: SceneBox, interval: RayInterval):
    """Rays of all pixels of all cameras (row-major, camera after camera) in model units."""
    rays = [camera.pixel_rays() for camera in cameras]
    origins = scene_box.points_to_model(np.concatenate([o for o, _ in rays]))
    directions = np.concatenate([d for _, d in rays])
    near = np.full(len(origins), interval.near)
    far = np.full(len(origins), interval.far)
    if interval.box_half_extent is not None:
        entry, exit_ = _cube_intersection(origins, directions, interval.box_half_extent)
        near, far = np.maximum(near, entry), np.minimum(far, exit_)
    return origins, directions, near, far


def _cube_intersection(origins: np.ndarray, directions: np.ndarray, half_extent: float) -> tuple[np.ndarray, np.ndarray]:
    """Slab test: entry and exit distances (R,) of rays through [-b, b]^3 (exit < entry = miss)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inverse = 1.0 / directions
        t_low = (-half_extent - origins) * inverse
        t_high = (half_extent - origins) * inverse
    entry = np.nanmax(np.minimum(t_low, t_high), axis=1)
    exit_ = np.nanmin(np.maximum(t_low, t_high), axis=1)
    return entry, exit_


def _split_flat(cameras: list[Camera], *arrays: np.ndarray) -> list[tuple[np.ndarray, ...]]:
    """Per camera, each flat (R, ...) array reshaped to (h, w, ...)."""
    views, start = [], 0
    for camera in cameras:
        stop = start + camera.width * camera.height
        views.append(tuple(a[start:stop].reshape(camera.height, camera.width, *a.shape[1:]) for a in arrays))
        start = stop
    return views


def _split_per_camera(cameras: list[Camera], distance, opacity, slot_probs) -> list[ViewRender]:
    return [ViewRender(camera, *view) for camera, view in zip(cameras, _split_flat(cameras, distance, opacity, slot_probs))]
