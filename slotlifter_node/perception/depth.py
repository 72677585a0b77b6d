"""Measured depth: what a camera's own depth image (RGB-D cameras, the simulator) adds to the masks.

The model segments the RGB images. Where a camera also delivers depth, its pixels give exact
points along their own rays (the rendered depth is coarse: 13 mm Chamfer on the benchmark), and
they show where the table is: the model's masks bleed onto the table around the objects, and a
pixel whose measured point lies on the table plane is background whatever the masks say.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slotlifter_node.geometry.camera import Camera
from slotlifter_node.perception.clouds import points_from_z_depth
from slotlifter_node.perception.inputs import PreparedView


@dataclass(frozen=True, eq=False)
class MeasuredDepth:
    """One camera's depth image, back-projected.

    camera: the camera at the depth image's size (h', w'); points: (h'*w', 3) world metres;
    valid: (h'*w',) bool, pixels with a measurement; colors: (h'*w', 3) uint8 RGB at each pixel.
    """

    camera: Camera
    points: np.ndarray
    valid: np.ndarray
    colors: np.ndarray

    def on_plane(self, plane: np.ndarray, distance: float) -> np.ndarray:
        """(h', w') bool: measured pixels within `distance` metres of plane (4,) a, b, c, d."""
        near = np.abs(self.points @ plane[:3] + plane[3]) < distance
        return (near & self.valid).reshape(self.camera.height, self.camera.width)


def measure(view: PreparedView, depth: np.ndarray) -> MeasuredDepth:
    """view: the camera and its native image; depth (h', w') metric z-depth, NaN or 0 = none, of
    any size (an OAK's stereo depth need not match its colour image)."""
    camera = view.native.resized(depth.shape[1], depth.shape[0])
    points, valid = points_from_z_depth(camera, depth)
    colors = nearest_resized(view.native_image, *depth.shape).reshape(-1, 3)
    return MeasuredDepth(camera, points, valid, colors)


def pinhole_depth(view: PreparedView, depth: np.ndarray, grid: Camera | None = None) -> np.ndarray:
    """The camera's depth image (any size, NaN or 0 = none) on the grid of the model's input view
    `view.pinhole` (or of `grid`, that view at another size), each pixel taking the depth pixel
    its ray falls in: (H, W) metres, NaN = none. For models that read depth
    (`ModelConfig.reads_measured_depth`)."""
    grid = view.pinhole if grid is None else grid
    camera = view.native.resized(depth.shape[1], depth.shape[0])
    origins, directions = grid.pixel_rays()
    pixels, _ = camera.project(origins + directions)
    cols = np.clip(np.floor(pixels[:, 0]).astype(int), 0, camera.width - 1)
    rows = np.clip(np.floor(pixels[:, 1]).astype(int), 0, camera.height - 1)
    sampled = depth[rows, cols].astype(np.float32)
    return np.where(sampled > 0, sampled, np.nan).reshape(grid.height, grid.width)


def measured_ray_distance(view: PreparedView, depth: np.ndarray, grid: Camera) -> np.ndarray:
    """(h, w) metres from the camera along each pixel ray of `grid` (the view's pinhole camera at
    some size, e.g. a render camera) to the surface the depth image measured; NaN = none."""
    return pinhole_depth(view, depth, grid) / axis_cosines(grid).reshape(grid.height, grid.width)


def axis_cosines(camera: Camera) -> np.ndarray:
    """(h*w,) cosine between each pixel's ray and the optical axis (distance * cosine = z-depth)."""
    _, directions = camera.pixel_rays()
    return directions @ camera.cam_to_world[:3, 2]


def nearest_resized(image: np.ndarray, height: int, width: int) -> np.ndarray:
    """(H, W, ...) -> (height, width, ...), each pixel taking the source pixel under its centre:
    nearest, because blending depths or labels across an object's edge invents values, and centre-
    aligned, because cv2's INTER_NEAREST shifts the image by up to a source pixel when shrinking."""
    rows = ((np.arange(height) + 0.5) * image.shape[0] / height).astype(int)
    cols = ((np.arange(width) + 0.5) * image.shape[1] / width).astype(int)
    return image[rows[:, None], cols]
