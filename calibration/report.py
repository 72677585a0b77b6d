"""What a calibration run writes: the rig file, ROS CameraInfo files, a report and a picture.

For `--out rigs/my-rig.yaml` the outputs are:

    rigs/my-rig.yaml                          the rig file (geometry/rig.py format)
    rigs/my-rig.calibration/camera_info/<camera>.yaml   ROS camera_info (camera_calibration_parsers
                                              format; K in ROS's convention, pixel centres at
                                              integers, i.e. cx, cy 0.5 px less than the rig file)
    rigs/my-rig.calibration/report.yaml       RMS per camera, residuals per view, rejected views
    rigs/my-rig.calibration/corners.png       per camera: every accepted view's detected corners
                                              (green) and the calibration's reprojection (red)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from slotlifter_node.geometry.conventions import OPENCV_TO_PROJECT_PIXELS
from slotlifter_calibration.board import BoardSpec, corner_positions
from slotlifter_calibration.calibrate import CalibrationResult, DetectedViews
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.rig import save_rig

PANEL_HEIGHT = 480


@dataclass(frozen=True)
class CalibrationOutputs:
    rig: Path
    camera_info: tuple[Path, ...]
    report: Path
    corners_png: Path


def write_outputs(result: CalibrationResult, detected: DetectedViews, spec: BoardSpec, rig_path: str | Path) -> CalibrationOutputs:
    rig_path = Path(rig_path)
    folder = rig_path.with_suffix(".calibration")
    (folder / "camera_info").mkdir(parents=True, exist_ok=True)
    rig_path.parent.mkdir(parents=True, exist_ok=True)
    header = (f"Calibrated with `slotlifter calibrate run` from a {spec.squares_x}x{spec.squares_y} ChArUco board "
              f"({spec.square_length * 1000:g} mm squares).\nReprojection RMS {result.rms_px:.3f} px; "
              f"report: {folder.name}/report.yaml")
    save_rig(result.rig, rig_path, header=header)
    infos = tuple(_write_camera_info(camera, folder / "camera_info" / f"{camera.name}.yaml") for camera in result.rig.cameras)
    report = folder / "report.yaml"
    report.write_text(yaml.safe_dump(_report_content(result), sort_keys=False, width=1000))
    corners = folder / "corners.png"
    cv2.imwrite(str(corners), cv2.cvtColor(corner_picture(result, detected, spec), cv2.COLOR_RGB2BGR))
    return CalibrationOutputs(rig_path, infos, report, corners)


def camera_info_content(camera: Camera) -> dict:
    """The camera_calibration_parsers YAML of one camera (plumb_bob, no rectification)."""
    K = camera.K.copy()
    K[:2, 2] -= OPENCV_TO_PROJECT_PIXELS
    dist = camera.dist if camera.dist.size else np.zeros(5)
    projection = np.concatenate([K, np.zeros((3, 1))], axis=1)

    def matrix(values: np.ndarray) -> dict:
        rows, cols = values.shape
        return {"rows": rows, "cols": cols, "data": [float(v) for v in values.reshape(-1)]}

    return {
        "image_width": int(camera.width), "image_height": int(camera.height), "camera_name": camera.name,
        "camera_matrix": matrix(K),
        "distortion_model": "plumb_bob" if dist.size <= 5 else "rational_polynomial",
        "distortion_coefficients": matrix(dist.reshape(1, -1)),
        "rectification_matrix": matrix(np.eye(3)),
        "projection_matrix": matrix(projection),
    }


def _write_camera_info(camera: Camera, path: Path) -> Path:
    path.write_text(yaml.safe_dump(camera_info_content(camera), sort_keys=False, default_flow_style=None, width=1000))
    return path


def _report_content(result: CalibrationResult) -> dict:
    return {
        "rms_px": result.rms_px,
        "cameras": [dataclasses.asdict(camera) for camera in result.cameras],
        "views": [dataclasses.asdict(view) for view in result.views],
        "rejected": [dataclasses.asdict(view) for view in result.rejected],
    }


def summary(result: CalibrationResult) -> str:
    """A few lines for the terminal: RMS per camera, the worst views, rejections by reason."""
    lines = [f"reprojection RMS {result.rms_px:.3f} px over {len(result.views)} views"]
    lines += [f"  {camera.camera:<16} {camera.views:4d} views   RMS {camera.rms_px:.3f} px" for camera in result.cameras]
    worst = sorted(result.views, key=lambda view: view.rms_px, reverse=True)[:3]
    lines += ["worst views:"] + [f"  {v.camera}/{v.view}: RMS {v.rms_px:.3f} px, max {v.max_px:.3f} px" for v in worst]
    if result.rejected:
        lines.append(f"rejected {len(result.rejected)} views:")
        lines += [f"  {view.camera}/{view.view}: {view.reason}" for view in result.rejected]
    return "\n".join(lines)


def corner_picture(result: CalibrationResult, detected: DetectedViews, spec: BoardSpec) -> np.ndarray:
    """(H, W, 3) uint8: one panel per camera, side by side."""
    corners_3d = corner_positions(spec)
    panels = []
    for camera in result.rig.cameras:
        canvas = (np.asarray(detected.sample_images[camera.name]) // 2).astype(np.uint8)
        canvas = np.repeat(canvas[..., None], 3, axis=2) if canvas.ndim == 2 else canvas.copy()
        for observation in (obs for obs in result.observations if obs.camera == camera.name):
            board_to_world = result.board_to_world[observation.view]
            points = corners_3d[observation.corners.ids] @ board_to_world[:3, :3].T + board_to_world[:3, 3]
            projected, _ = camera.project(points)
            for detected_px, projected_px in zip(observation.corners.pixels, projected):
                cv2.circle(canvas, _cv_point(detected_px), 3, (0, 255, 0), 1, cv2.LINE_AA)
                cv2.circle(canvas, _cv_point(projected_px), 1, (255, 0, 0), -1, cv2.LINE_AA)
        cv2.putText(canvas, camera.name, (10, 30), cv2.FONT_HERSHEY_SIMPLEX, 1.0, (255, 255, 255), 2, cv2.LINE_AA)
        scale = PANEL_HEIGHT / canvas.shape[0]
        panels.append(cv2.resize(canvas, (int(round(canvas.shape[1] * scale)), PANEL_HEIGHT), interpolation=cv2.INTER_AREA))
    return np.concatenate(panels, axis=1)


def _cv_point(pixel: np.ndarray) -> tuple[int, int]:
    """Project-convention pixel -> OpenCV drawing coordinates (integer pixel centres)."""
    return tuple(int(round(value - OPENCV_TO_PROJECT_PIXELS)) for value in pixel)
