"""Multi-camera rig calibration from ChArUco board views.

Steps (each a function below):
1. `detect_views`: ChArUco corners in every image; views with too few or collinear corners are
   rejected with the reason.
2. `calibrate_intrinsics`: per camera, OpenCV's calibrateCamera (pinhole + 5 plumb_bob
   coefficients k1, k2, p1, p2, k3); views whose error is far above the camera's median are
   rejected as outliers and the camera is recalibrated without them.
3. `initial_rig_poses`: camera-to-camera transforms from views that two cameras share, chained
   outwards from the reference camera; each board pose seen by any posed camera.
4. `refine`: one least-squares problem over all intrinsics, camera poses and board poses
   (scipy least_squares with the Jacobian's sparsity given), so every camera's calibration is
   consistent with every other's. Plain squares, no robust loss: outlier views are already gone
   after step 2, and a robust loss made the sparse solver converge many times slower.

Frames: the rig frame is the reference camera's optical frame, unless `world_view` names a view
in which the board lay on the table: then the world frame is the table frame that board defines
(origin at the board's outer top-left corner, x along its columns, z up out of the table).
Pixels follow the project's convention (centres at +0.5; `board.detect_corners` converts).
"""

from __future__ import annotations

import collections
from dataclasses import dataclass, field
from typing import Iterable

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from slotlifter_node.geometry.conventions import OPENCV_TO_PROJECT_PIXELS
from slotlifter_calibration.board import BoardSpec, CornerDetection, CornerDetector, corner_positions, opencv_board
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.rig import Rig

# board frame (OpenCV: z into the board) -> table frame (z up) for a board lying face up
BOARD_TO_TABLE_FLIP = np.diag([1.0, -1.0, -1.0, 1.0])
DISTORTION_COEFFICIENTS = 5  # plumb_bob: k1, k2, p1, p2, k3
_INTRINSIC_COUNT = 4 + DISTORTION_COEFFICIENTS


class CalibrationError(RuntimeError):
    """The views cannot calibrate the rig (a camera has too few views, cameras share none...)."""


@dataclass(frozen=True)
class CalibrationConfig:
    """How views are judged and how the rig frame is placed."""

    min_corners: int = 8  # a view with fewer detected corners is rejected
    min_views_per_camera: int = 4  # fewer accepted views -> the camera cannot be calibrated
    outlier_factor: float = 3.0  # a view whose RMS exceeds this x the camera's median RMS ...
    outlier_min_px: float = 1.0  # ... and this many pixels is rejected as an outlier
    reference_camera: str | None = None  # the rig frame's camera; None = the first camera
    world_view: str | None = None  # a view with the board on the table defines the world frame
    rig_name: str = "calibrated-rig"
    frame_id: str = "world"
    workspace_padding_m: float = 0.05  # workspace = the board corners' bounds, padded by this


@dataclass(frozen=True)
class LabelledImage:
    """One image of the board. view: the capture it belongs to (same view id = same board pose)."""

    camera: str
    view: str
    image: np.ndarray  # (H, W, 3) uint8 RGB or (H, W) uint8 grey


@dataclass(frozen=True, eq=False)
class Observation:
    """The board corners one camera saw in one view (pixels: project convention)."""

    camera: str
    view: str
    corners: CornerDetection


@dataclass(frozen=True)
class RejectedView:
    camera: str
    view: str
    reason: str


@dataclass(frozen=True, eq=False)
class DetectedViews:
    """Everything detection produced: accepted observations, rejections, image sizes, samples.

    image_sizes: camera -> (width, height); sample_images: camera -> its first image (for the
    report's corner picture).
    """

    observations: tuple[Observation, ...]
    rejected: tuple[RejectedView, ...]
    image_sizes: dict[str, tuple[int, int]]
    sample_images: dict[str, np.ndarray]

    @property
    def cameras(self) -> tuple[str, ...]:
        return tuple(self.image_sizes)


@dataclass(frozen=True)
class ViewResidual:
    """Reprojection error of one observation after refinement (pixels)."""

    camera: str
    view: str
    corners: int
    rms_px: float
    max_px: float


@dataclass(frozen=True)
class CameraResidual:
    camera: str
    views: int
    rms_px: float


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """The calibrated rig and the evidence for it.

    board_to_world: view -> (4, 4) pose of the board in the world frame.
    """

    rig: Rig
    board_to_world: dict[str, np.ndarray]
    cameras: tuple[CameraResidual, ...]
    views: tuple[ViewResidual, ...]
    rejected: tuple[RejectedView, ...]
    rms_px: float
    observations: tuple[Observation, ...] = field(repr=False, default=())


def detect_views(images: Iterable[LabelledImage], spec: BoardSpec, config: CalibrationConfig,
                 total: int | None = None) -> DetectedViews:
    """Detect corners in every image, keeping the usable views."""
    detector = CornerDetector(spec)
    board = opencv_board(spec)
    observations, rejected = [], []
    sizes: dict[str, tuple[int, int]] = {}
    samples: dict[str, np.ndarray] = {}
    for item in tqdm(images, total=total, desc="detecting corners", unit="image"):
        size = (item.image.shape[1], item.image.shape[0])
        if sizes.setdefault(item.camera, size) != size:
            raise CalibrationError(f"camera {item.camera!r}, view {item.view!r}: image is {size[0]}x{size[1]}, "
                                   f"earlier images were {sizes[item.camera][0]}x{sizes[item.camera][1]}")
        samples.setdefault(item.camera, item.image)
        corners = detector.detect(item.image)
        reason = _rejection_reason(corners, board, config)
        if reason:
            rejected.append(RejectedView(item.camera, item.view, reason))
        else:
            observations.append(Observation(item.camera, item.view, corners))
    return DetectedViews(tuple(observations), tuple(rejected), sizes, samples)


def _rejection_reason(corners: CornerDetection, board, config: CalibrationConfig) -> str:
    if len(corners) < config.min_corners:
        return f"{len(corners)} corners detected, fewer than {config.min_corners}"
    if board.checkCharucoCornersCollinear(corners.ids.astype(np.int32).reshape(-1, 1)):
        return "corners lie on one line (pose is ambiguous)"
    return ""


@dataclass(frozen=True, eq=False)
class _Intrinsics:
    """One camera after step 2: K and dist (project convention), board_to_camera per view."""

    K: np.ndarray
    dist: np.ndarray
    board_to_camera: dict[str, np.ndarray]


def calibrate_intrinsics(detected: DetectedViews, spec: BoardSpec, config: CalibrationConfig
                         ) -> tuple[dict[str, _Intrinsics], list[RejectedView], list[Observation]]:
    """Per-camera intrinsics; returns them, the outlier views rejected, and the kept observations."""
    corners_3d = corner_positions(spec)
    per_camera = collections.defaultdict(list)
    for observation in detected.observations:
        per_camera[observation.camera].append(observation)
    intrinsics, rejected, kept = {}, [], []
    for camera in tqdm(detected.cameras, desc="intrinsics", unit="camera"):
        observations = per_camera[camera]
        while True:
            _check_view_count(camera, observations, config)
            result, view_errors = _opencv_calibrate(observations, detected.image_sizes[camera], corners_3d)
            median = float(np.median(view_errors))
            outliers = [index for index, error in enumerate(view_errors)
                        if error > max(config.outlier_factor * median, config.outlier_min_px)]
            if not outliers:
                break
            rejected += [RejectedView(camera, observations[index].view,
                                      f"outlier: {view_errors[index]:.2f} px RMS, camera median {median:.2f} px")
                         for index in outliers]
            observations = [obs for index, obs in enumerate(observations) if index not in outliers]
        intrinsics[camera] = result
        kept += observations
    return intrinsics, rejected, kept


def _check_view_count(camera: str, observations: list[Observation], config: CalibrationConfig) -> None:
    if len(observations) < config.min_views_per_camera:
        raise CalibrationError(
            f"camera {camera!r}: {len(observations)} usable views, at least {config.min_views_per_camera} needed; "
            f"show it the board from more positions and angles")


def _opencv_calibrate(observations: list[Observation], size: tuple[int, int], corners_3d: np.ndarray
                      ) -> tuple[_Intrinsics, list[float]]:
    object_points = [corners_3d[obs.corners.ids].astype(np.float32) for obs in observations]
    image_points = [(obs.corners.pixels - OPENCV_TO_PROJECT_PIXELS).astype(np.float32) for obs in observations]
    _, K, dist, rvecs, tvecs, _, _, view_errors = cv2.calibrateCameraExtended(
        object_points, image_points, size, None, None)
    K = K.copy()
    K[:2, 2] += OPENCV_TO_PROJECT_PIXELS
    poses = {obs.view: _pose_matrix(rvec.reshape(3), tvec.reshape(3)) for obs, rvec, tvec in zip(observations, rvecs, tvecs)}
    return _Intrinsics(K, dist.reshape(-1)[:DISTORTION_COEFFICIENTS], poses), view_errors.reshape(-1).tolist()


def _pose_matrix(rotation_vector: np.ndarray, translation: np.ndarray) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_rotvec(rotation_vector).as_matrix()
    pose[:3, 3] = translation
    return pose


def initial_rig_poses(intrinsics: dict[str, _Intrinsics], reference: str
                      ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """camera -> cam_to_rig and view -> board_to_rig, chained out from the reference camera."""
    cam_to_rig = {reference: np.eye(4)}
    frontier = [reference]
    while frontier:
        posed = frontier.pop(0)
        for camera, other in intrinsics.items():
            if camera in cam_to_rig:
                continue
            shared = sorted(set(intrinsics[posed].board_to_camera) & set(other.board_to_camera))
            if not shared:
                continue
            # camera -> posed camera through the board of each shared view, then averaged
            relative = [intrinsics[posed].board_to_camera[view] @ np.linalg.inv(other.board_to_camera[view]) for view in shared]
            cam_to_rig[camera] = cam_to_rig[posed] @ _mean_pose(relative)
            frontier.append(camera)
    unposed = sorted(set(intrinsics) - set(cam_to_rig))
    if unposed:
        raise CalibrationError(f"cameras {unposed} share no accepted board view with camera {reference!r} "
                               f"or with any camera connected to it; capture views the cameras see together")
    board_to_rig = {}
    for camera, result in intrinsics.items():
        for view, board_to_camera in result.board_to_camera.items():
            board_to_rig.setdefault(view, cam_to_rig[camera] @ board_to_camera)
    return cam_to_rig, board_to_rig


def _mean_pose(poses: list[np.ndarray]) -> np.ndarray:
    """Rotation: the chordal L2 mean; translation: the median (robust to a bad shared view)."""
    mean = np.eye(4)
    mean[:3, :3] = Rotation.from_matrix(np.stack([pose[:3, :3] for pose in poses])).mean().as_matrix()
    mean[:3, 3] = np.median(np.stack([pose[:3, 3] for pose in poses]), axis=0)
    return mean


def project_with_distortion(points_cam: np.ndarray, intrinsics: np.ndarray) -> np.ndarray:
    """Camera-frame points (N, 3) -> pixels (N, 2) with per-point (N, 9) [fx, fy, cx, cy, k1, k2, p1, p2, k3].

    OpenCV's plumb_bob model, vectorised over points that belong to different cameras (what
    `Camera.project` does for one camera through cv2.projectPoints).
    """
    fx, fy, cx, cy, k1, k2, p1, p2, k3 = intrinsics.T
    x, y = points_cam[:, 0] / points_cam[:, 2], points_cam[:, 1] / points_cam[:, 2]
    r2 = x * x + y * y
    radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([fx * xd + cx, fy * yd + cy], axis=1)


class _Problem:
    """The refinement's parameter vector and residuals.

    Layout: per camera [fx, fy, cx, cy, k1, k2, p1, p2, k3]; per non-reference camera its
    rig-to-camera pose [rotation vector (3), translation (3)]; per view board_to_rig [rotvec, t].
    Residuals: for every observed corner, projected minus detected pixel (u, v).
    """

    def __init__(self, cameras: list[str], reference: str, views: list[str], observations: list[Observation],
                 corners_3d: np.ndarray) -> None:
        self.cameras, self.views = cameras, views
        self.posed = [camera for camera in cameras if camera != reference]
        camera_index = {name: index for index, name in enumerate(cameras)}
        view_index = {name: index for index, name in enumerate(views)}
        self.obs_camera = np.concatenate([np.full(len(o.corners), camera_index[o.camera]) for o in observations])
        self.obs_view = np.concatenate([np.full(len(o.corners), view_index[o.view]) for o in observations])
        self.obs_points = np.concatenate([corners_3d[o.corners.ids] for o in observations])
        self.obs_pixels = np.concatenate([o.corners.pixels for o in observations])
        self.pose_offset = len(cameras) * _INTRINSIC_COUNT
        self.view_offset = self.pose_offset + 6 * len(self.posed)

    def pack(self, intrinsics: dict[str, _Intrinsics], cam_to_rig: dict[str, np.ndarray],
             board_to_rig: dict[str, np.ndarray]) -> np.ndarray:
        parts = [np.concatenate([intrinsics[c].K[[0, 1, 0, 1], [0, 1, 2, 2]], intrinsics[c].dist]) for c in self.cameras]
        parts += [_pose_vector(np.linalg.inv(cam_to_rig[camera])) for camera in self.posed]
        parts += [_pose_vector(board_to_rig[view]) for view in self.views]
        return np.concatenate(parts)

    def unpack(self, params: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """-> intrinsics (C, 9), rig_to_camera (C, 4, 4), board_to_rig (V, 4, 4)."""
        intrinsics = params[: self.pose_offset].reshape(len(self.cameras), _INTRINSIC_COUNT)
        rig_to_camera = np.tile(np.eye(4), (len(self.cameras), 1, 1))
        posed = _pose_matrices(params[self.pose_offset: self.view_offset].reshape(-1, 6))
        rig_to_camera[[self.cameras.index(camera) for camera in self.posed]] = posed
        board_to_rig = _pose_matrices(params[self.view_offset:].reshape(-1, 6))
        return intrinsics, rig_to_camera, board_to_rig

    def residuals(self, params: np.ndarray) -> np.ndarray:
        return (self.reprojection(params) - self.obs_pixels).reshape(-1)

    def reprojection(self, params: np.ndarray) -> np.ndarray:
        intrinsics, rig_to_camera, board_to_rig = self.unpack(params)
        board_to_camera = rig_to_camera[self.obs_camera] @ board_to_rig[self.obs_view]
        points = np.einsum("nij,nj->ni", board_to_camera[:, :3, :3], self.obs_points) + board_to_camera[:, :3, 3]
        return project_with_distortion(points, intrinsics[self.obs_camera])

    def sparsity(self) -> lil_matrix:
        pattern = lil_matrix((2 * len(self.obs_pixels), self.view_offset + 6 * len(self.views)), dtype=np.int8)
        rows = np.arange(len(self.obs_pixels))
        for axis in (0, 1):
            for column in range(_INTRINSIC_COUNT):
                pattern[2 * rows + axis, self.obs_camera * _INTRINSIC_COUNT + column] = 1
            for column in range(6):
                pattern[2 * rows + axis, self.view_offset + 6 * self.obs_view + column] = 1
            for slot, camera in enumerate(self.posed):
                mine = rows[self.obs_camera == self.cameras.index(camera)]
                for column in range(6):
                    pattern[2 * mine + axis, self.pose_offset + 6 * slot + column] = 1
        return pattern


def _pose_vector(pose: np.ndarray) -> np.ndarray:
    return np.concatenate([Rotation.from_matrix(pose[:3, :3]).as_rotvec(), pose[:3, 3]])


def _pose_matrices(vectors: np.ndarray) -> np.ndarray:
    """(N, 6) [rotvec, t] -> (N, 4, 4)."""
    poses = np.tile(np.eye(4), (len(vectors), 1, 1))
    if len(vectors):
        poses[:, :3, :3] = Rotation.from_rotvec(vectors[:, :3]).as_matrix()
        poses[:, :3, 3] = vectors[:, 3:]
    return poses


def calibrate_rig(detected: DetectedViews, spec: BoardSpec, config: CalibrationConfig = CalibrationConfig()) -> CalibrationResult:
    """Steps 2-4 on detected views: the calibrated rig with its residuals."""
    if not detected.cameras:
        raise CalibrationError("no images to calibrate from")
    reference = config.reference_camera or detected.cameras[0]
    if reference not in detected.cameras:
        raise CalibrationError(f"reference camera {reference!r} has no images; cameras: {list(detected.cameras)}")
    intrinsics, outliers, observations = calibrate_intrinsics(detected, spec, config)
    cam_to_rig, board_to_rig = initial_rig_poses(intrinsics, reference)
    cameras = list(detected.cameras)
    views = sorted(board_to_rig)
    problem = _Problem(cameras, reference, views, observations, corner_positions(spec))
    with tqdm(total=1, desc="joint refinement", unit="solve") as progress:
        solution = least_squares(problem.residuals, problem.pack(intrinsics, cam_to_rig, board_to_rig),
                                 jac_sparsity=problem.sparsity(), x_scale="jac", method="trf")
        progress.update()
    return _result(problem, solution.x, detected, observations, outliers, config)


def _result(problem: _Problem, params: np.ndarray, detected: DetectedViews, observations: list[Observation],
            outliers: list[RejectedView], config: CalibrationConfig) -> CalibrationResult:
    intrinsic_params, rig_to_camera, board_to_rig = problem.unpack(params)
    rig_to_world = _rig_to_world(dict(zip(problem.views, board_to_rig)), config)
    cameras = tuple(
        Camera(name, *detected.image_sizes[name], _K(intrinsic_params[index]), rig_to_world @ np.linalg.inv(rig_to_camera[index]),
               intrinsic_params[index, 4:])
        for index, name in enumerate(problem.cameras))
    board_to_world = {view: rig_to_world @ pose for view, pose in zip(problem.views, board_to_rig)}
    errors = np.linalg.norm(problem.reprojection(params) - problem.obs_pixels, axis=1)
    view_residuals = _view_residuals(observations, errors)
    camera_residuals = tuple(
        CameraResidual(name, int(np.sum([v.camera == name for v in view_residuals])), float(np.sqrt(np.mean(errors[problem.obs_camera == index] ** 2))))
        for index, name in enumerate(problem.cameras))
    workspace_min, workspace_max = _workspace(board_to_world, problem.obs_points, config)
    rig = Rig(config.rig_name, config.frame_id, cameras, rig_to_world, workspace_min, workspace_max)
    return CalibrationResult(rig, board_to_world, camera_residuals, view_residuals,
                             tuple(detected.rejected) + tuple(outliers), float(np.sqrt(np.mean(errors**2))), tuple(observations))


def _K(params: np.ndarray) -> np.ndarray:
    fx, fy, cx, cy = params[:4]
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def _view_residuals(observations: list[Observation], errors: np.ndarray) -> tuple[ViewResidual, ...]:
    residuals, start = [], 0
    for observation in observations:
        view_errors = errors[start: start + len(observation.corners)]
        start += len(observation.corners)
        residuals.append(ViewResidual(observation.camera, observation.view, len(view_errors),
                                      float(np.sqrt(np.mean(view_errors**2))), float(view_errors.max())))
    return tuple(residuals)


def _rig_to_world(board_to_rig: dict[str, np.ndarray], config: CalibrationConfig) -> np.ndarray:
    if config.world_view is None:
        return np.eye(4)
    if config.world_view not in board_to_rig:
        raise CalibrationError(f"world_view {config.world_view!r} is not an accepted view; accepted: {sorted(board_to_rig)}")
    return np.linalg.inv(board_to_rig[config.world_view] @ BOARD_TO_TABLE_FLIP)


def _workspace(board_to_world: dict[str, np.ndarray], board_points: np.ndarray, config: CalibrationConfig
               ) -> tuple[np.ndarray, np.ndarray]:
    """The bounds of every board corner position seen, padded: where the board was, objects can be."""
    corners = np.unique(board_points, axis=0)
    world = np.concatenate([corners @ pose[:3, :3].T + pose[:3, 3] for pose in board_to_world.values()])
    return world.min(axis=0) - config.workspace_padding_m, world.max(axis=0) + config.workspace_padding_m


def calibrate(images: Iterable[LabelledImage], spec: BoardSpec, config: CalibrationConfig = CalibrationConfig(),
              total: int | None = None) -> CalibrationResult:
    """Images of the board -> the calibrated rig (all steps)."""
    return calibrate_rig(detect_views(images, spec, config, total), spec, config)

