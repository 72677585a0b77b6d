"""Ray-casting renderer (Embree through trimesh/embreex): RGB, metric z-depth, instance ids.

Shading: Lambert + ambient from one directional light with hard shadows (a shadow ray per hit),
an optional Blinn-Phong highlight, flat face normals, two-sided faces. Textured planes (the
table, a calibration board) look their texture up at the hit point. The Embree scene is built
once per scene (`SceneRenderer`); a view casts all of its rays in one call, and everything after
is vectorised numpy. Lens distortion comes for free from `Camera.pixel_rays`, which undistorts.
"""

from __future__ import annotations

import numpy as np
import trimesh
from trimesh.ray.ray_pyembree import RayMeshIntersector

from slotlifter_node.data.format import ViewImages
from slotlifter_node.geometry.camera import Camera, pixel_centers
from slotlifter_sim.config import RenderSettings
from slotlifter_sim.scenes import Scene

SHININESS = 40.0
SHADOW_OFFSET = 1e-4  # metres along the normal, so that a shadow ray leaves its own surface
NO_PLANE = -1


class SceneRenderer:
    """Renders one scene from any camera. Build once per scene, then call `render` per view."""

    def __init__(self, scene: Scene, settings: RenderSettings = RenderSettings()) -> None:
        if settings.supersample < 1:
            raise ValueError(f"RenderSettings.supersample must be >= 1, got {settings.supersample}")
        self.scene = scene
        self.settings = settings
        meshes, face_instance, face_color, face_plane = [], [], [], []
        for obj in scene.objects:
            mesh = obj.world_mesh()
            meshes.append(mesh)
            face_instance.append(np.full(len(mesh.faces), obj.object_id, np.uint8))
            face_color.append(np.tile(np.asarray(obj.color), (len(mesh.faces), 1)))
            face_plane.append(np.full(len(mesh.faces), NO_PLANE))
        for index, plane in enumerate(scene.planes):
            mesh = _plane_mesh(plane.plane_to_world, plane.size)
            meshes.append(mesh)
            face_instance.append(np.zeros(len(mesh.faces), np.uint8))
            face_color.append(np.zeros((len(mesh.faces), 3)))
            face_plane.append(np.full(len(mesh.faces), index))
        self.mesh = trimesh.util.concatenate(meshes)
        self.face_instance = np.concatenate(face_instance)
        self.face_color = np.concatenate(face_color)
        self.face_plane = np.concatenate(face_plane)
        self.face_normal = np.asarray(self.mesh.face_normals, dtype=np.float64)
        self.face_point = self.mesh.vertices[self.mesh.faces[:, 0]]
        self.intersector = RayMeshIntersector(self.mesh)
        self.to_light = np.asarray(scene.lighting.to_light, dtype=np.float64)
        self.plane_from_world = [np.linalg.inv(plane.plane_to_world) for plane in scene.planes]

    def render(self, camera: Camera) -> ViewImages:
        """rgb (H, W, 3) uint8, depth (H, W) float32 metres (NaN = no hit), instance (H, W) uint8."""
        origins, directions = camera.pixel_rays()
        color, distance, face = self._cast(origins, directions)
        if self.settings.supersample > 1:
            color = self._supersampled_color(camera)
        forward = camera.cam_to_world[:3, 2]
        depth = np.where(face >= 0, distance * (directions @ forward), np.nan)
        instance = np.where(face >= 0, self.face_instance[np.maximum(face, 0)], 0).astype(np.uint8)
        shape = (camera.height, camera.width)
        rgb = np.round(np.clip(color, 0.0, 1.0) * 255).astype(np.uint8)
        return ViewImages(rgb=rgb.reshape(*shape, 3), depth=depth.astype(np.float32).reshape(shape), instance=instance.reshape(shape))

    def _supersampled_color(self, camera: Camera) -> np.ndarray:
        """(H*W, 3) colour averaged over an s x s grid of sub-pixel rays."""
        s = self.settings.supersample
        offsets = (np.arange(s) + 0.5) / s - 0.5
        centres = pixel_centers(camera.width, camera.height).reshape(-1, 1, 2)
        grid = np.stack(np.meshgrid(offsets, offsets), axis=-1).reshape(1, -1, 2)
        origins, directions = camera.pixel_rays((centres + grid).reshape(-1, 2))
        color, _, _ = self._cast(origins, directions)
        return color.reshape(-1, s * s, 3).mean(axis=1)

    def _cast(self, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rays (R, 3) -> colour (R, 3) in [0, 1], distance along the ray (R,), face index (R,), -1 = miss."""
        face = np.asarray(self.intersector.intersects_first(origins, directions), dtype=np.int64)
        color = np.tile(np.asarray(self.scene.background_color), (len(face), 1))
        distance = np.full(len(face), np.nan)
        hit = face >= 0
        if not hit.any():
            return color, distance, face
        hit_face, ray_origin, ray_direction = face[hit], origins[hit], directions[hit]
        normal = self.face_normal[hit_face]
        # exact float64 hit distance from the face's plane (Embree itself works in float32)
        t = np.einsum("ij,ij->i", self.face_point[hit_face] - ray_origin, normal) / np.einsum("ij,ij->i", ray_direction, normal)
        points = ray_origin + t[:, None] * ray_direction
        normal = np.where((np.einsum("ij,ij->i", normal, ray_direction) > 0)[:, None], -normal, normal)
        albedo = self._albedo(hit_face, points)
        color[hit] = self._shade(albedo, points, normal, ray_direction)
        distance[hit] = t
        return color, distance, face

    def _albedo(self, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
        albedo = self.face_color[faces].copy()
        for index, plane in enumerate(self.scene.planes):
            on_plane = self.face_plane[faces] == index
            if on_plane.any():
                albedo[on_plane] = _texture_lookup(plane.texture, plane.size, points[on_plane] @ self.plane_from_world[index][:3, :3].T + self.plane_from_world[index][:3, 3])
        return albedo

    def _shade(self, albedo: np.ndarray, points: np.ndarray, normal: np.ndarray, view_direction: np.ndarray) -> np.ndarray:
        lighting = self.scene.lighting
        lambert = np.clip(normal @ self.to_light, 0.0, None)
        lit = lambert > 0
        if self.settings.shadows and lit.any():
            shadow_origins = points[lit] + normal[lit] * SHADOW_OFFSET
            blocked = self.intersector.intersects_any(shadow_origins, np.broadcast_to(self.to_light, shadow_origins.shape))
            lit[np.flatnonzero(lit)[blocked]] = False
        lambert = lambert * lit
        color = albedo * (lighting.ambient + (1.0 - lighting.ambient) * lambert)[:, None]
        if self.settings.specular and lighting.specular > 0:
            halfway = self.to_light - view_direction
            halfway /= np.linalg.norm(halfway, axis=1, keepdims=True)
            highlight = lighting.specular * np.clip(np.einsum("ij,ij->i", normal, halfway), 0.0, None) ** SHININESS * lit
            color = color + highlight[:, None]
        return color


def _plane_mesh(plane_to_world: np.ndarray, size: tuple[float, float]) -> trimesh.Trimesh:
    w, h = size
    corners = np.array([[-w / 2, -h / 2, 0], [w / 2, -h / 2, 0], [w / 2, h / 2, 0], [-w / 2, h / 2, 0]])
    mesh = trimesh.Trimesh(corners, [[0, 1, 2], [0, 2, 3]], process=False)
    return mesh.apply_transform(plane_to_world)


def _texture_lookup(texture: np.ndarray, size: tuple[float, float], points_plane: np.ndarray) -> np.ndarray:
    """Nearest texel at plane-frame points (N, 3) -> (N, 3) colour in [0, 1]."""
    rows, cols = texture.shape[:2]
    col = np.clip(((points_plane[:, 0] / size[0]) + 0.5) * cols, 0, cols - 1).astype(np.int64)
    row = np.clip(((points_plane[:, 1] / size[1]) + 0.5) * rows, 0, rows - 1).astype(np.int64)
    return texture[row, col].astype(np.float64) / 255.0


def render_views(scene: Scene, cameras: tuple[Camera, ...], settings: RenderSettings = RenderSettings()) -> dict[str, ViewImages]:
    """Camera name -> images, building the Embree scene once."""
    renderer = SceneRenderer(scene, settings)
    return {camera.name: renderer.render(camera) for camera in cameras}
