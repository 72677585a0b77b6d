"""ChArUco calibration boards: the YAML spec, the OpenCV board, detection and printing.

A board spec (`calibration/boards/*.yaml`) names everything needed to rebuild the exact board:

    squares_x: 9              # chessboard squares along the board's x axis (columns)
    squares_y: 6              # ... along y (rows)
    square_length: 0.040      # metres, side of one chessboard square as printed
    marker_length: 0.030      # metres, side of one ArUco marker inside a white square
    dictionary: DICT_5X5_100  # any cv2.aruco.DICT_* name
    legacy_pattern: false     # true for boards printed by OpenCV < 4.6 or calib.io (even rows only)

Board frame (OpenCV's): origin at the outer top-left corner of the printed board, x along the
columns, y along the rows, z into the board; metres. Corner ids are OpenCV's ChArUco ids.

Pixel convention: OpenCV puts pixel centres at integer coordinates, this project at +0.5
(`geometry.camera`). `detect_corners` returns this project's convention, so its output feeds
`Camera.project` and the calibration without further shifts.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from slotlifter_node.geometry.conventions import OPENCV_TO_PROJECT_PIXELS


class BoardSpecError(ValueError):
    """A board YAML that is missing a field or describes an impossible board."""


@dataclass(frozen=True)
class BoardSpec:
    """A printed ChArUco board. Fields as in the module docstring."""

    squares_x: int
    squares_y: int
    square_length: float
    marker_length: float
    dictionary: str = "DICT_5X5_100"
    legacy_pattern: bool = False

    def __post_init__(self) -> None:
        if self.squares_x < 2 or self.squares_y < 2:
            raise BoardSpecError(f"board needs at least 2x2 squares, got {self.squares_x}x{self.squares_y}")
        if not 0 < self.marker_length < self.square_length:
            raise BoardSpecError(
                f"marker_length must be positive and smaller than square_length, "
                f"got marker_length={self.marker_length}, square_length={self.square_length}")
        if not self.dictionary.startswith("DICT_") or not hasattr(cv2.aruco, self.dictionary):
            raise BoardSpecError(f"dictionary {self.dictionary!r} is not a cv2.aruco DICT_* name")
        markers_needed = (self.squares_x * self.squares_y) // 2
        markers_available = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary)).bytesList.shape[0]
        if markers_needed > markers_available:
            raise BoardSpecError(
                f"a {self.squares_x}x{self.squares_y} board needs {markers_needed} markers, "
                f"{self.dictionary} has only {markers_available}")

    @property
    def size_m(self) -> tuple[float, float]:
        """(width, height) of the printed board in metres."""
        return self.squares_x * self.square_length, self.squares_y * self.square_length

    @property
    def corner_count(self) -> int:
        return (self.squares_x - 1) * (self.squares_y - 1)


_FIELD_TYPES = {"squares_x": int, "squares_y": int, "square_length": float, "marker_length": float,
                "dictionary": str, "legacy_pattern": bool}


def _typed_field(path: Path, name: str, value):
    kind = _FIELD_TYPES[name]
    # bool is an int in Python, and YAML writes 0.04 and 1 alike for a float field
    accepted = (int, float) if kind is float else (kind,)
    if isinstance(value, bool) != (kind is bool) or not isinstance(value, accepted):
        raise BoardSpecError(f"{path}: field {name!r} must be {kind.__name__}, got {value!r}")
    return kind(value)


def load_board(path: str | Path) -> BoardSpec:
    """Read a board spec YAML; errors name the file and the field."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as error:
        raise BoardSpecError(f"{path}: cannot read board spec: {error}") from error
    if not isinstance(data, dict):
        raise BoardSpecError(f"{path}: expected a mapping of board fields, got {type(data).__name__}")
    unknown = sorted(set(data) - set(_FIELD_TYPES))
    if unknown:
        raise BoardSpecError(f"{path}: unknown field(s) {unknown}; expected {sorted(_FIELD_TYPES)}")
    values = {name: _typed_field(path, name, data[name]) for name in _FIELD_TYPES if name in data}
    missing = [name for name in ("squares_x", "squares_y", "square_length", "marker_length") if name not in values]
    if missing:
        raise BoardSpecError(f"{path}: missing field(s) {missing}")
    try:
        return BoardSpec(**values)
    except BoardSpecError as error:
        raise BoardSpecError(f"{path}: {error}") from error


def opencv_board(spec: BoardSpec) -> cv2.aruco.CharucoBoard:
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, spec.dictionary))
    board = cv2.aruco.CharucoBoard((spec.squares_x, spec.squares_y), spec.square_length, spec.marker_length, dictionary)
    board.setLegacyPattern(spec.legacy_pattern)
    return board


def corner_positions(spec: BoardSpec) -> np.ndarray:
    """(N, 3) board-frame metres of every inner chessboard corner, indexed by ChArUco corner id."""
    return np.asarray(opencv_board(spec).getChessboardCorners(), dtype=np.float64)


@dataclass(frozen=True, eq=False)
class CornerDetection:
    """The board corners found in one image.

    ids: (N,) int ChArUco corner ids, ascending.
    pixels: (N, 2) float64 sub-pixel positions, this project's pixel convention (centres at +0.5).
    """

    ids: np.ndarray
    pixels: np.ndarray

    def __len__(self) -> int:
        return len(self.ids)


class CornerDetector:
    """Finds ChArUco corners; build once per board (the OpenCV detector is reusable)."""

    def __init__(self, spec: BoardSpec) -> None:
        self.spec = spec
        parameters = cv2.aruco.DetectorParameters()
        # sub-pixel refinement of the marker corners helps the ChArUco interpolation on small boards
        parameters.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        self._detector = cv2.aruco.CharucoDetector(opencv_board(spec), cv2.aruco.CharucoParameters(), parameters)

    def detect(self, image: np.ndarray) -> CornerDetection:
        """image: (H, W, 3) uint8 RGB or (H, W) uint8 grey -> the detected corners (maybe none)."""
        grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
        corners, ids, _, _ = self._detector.detectBoard(grey)
        if ids is None or len(ids) == 0:
            return CornerDetection(np.zeros(0, dtype=np.int64), np.zeros((0, 2)))
        ids = ids.reshape(-1).astype(np.int64)
        pixels = corners.reshape(-1, 2).astype(np.float64) + OPENCV_TO_PROJECT_PIXELS
        order = np.argsort(ids)
        return CornerDetection(ids[order], pixels[order])


def board_image(spec: BoardSpec, pixels_per_square: int = 100, margin_px: int = 0) -> np.ndarray:
    """(H, W) uint8 image of the board, `pixels_per_square` per square, plus a white margin.

    Without a margin, pixel (row, col) covers board-frame [col, col+1) x [row, row+1) divided by
    pixels_per_square / square_length: the texture a renderer can lay on the board plane.
    """
    width, height = spec.squares_x * pixels_per_square, spec.squares_y * pixels_per_square
    board = opencv_board(spec).generateImage((width, height), marginSize=0, borderBits=1)
    return cv2.copyMakeBorder(board, margin_px, margin_px, margin_px, margin_px, cv2.BORDER_CONSTANT, value=255)


def write_printable(spec: BoardSpec, out: str | Path, dpi: int = 300, margin_mm: float = 10.0) -> Path:
    """Write a PNG that prints at the spec's true size at `dpi` (the DPI is stored in the file)."""
    from PIL import Image

    pixels_per_metre = dpi / 0.0254
    pixels_per_square = int(round(spec.square_length * pixels_per_metre))
    margin_px = int(round(margin_mm / 1000 * pixels_per_metre))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(board_image(spec, pixels_per_square, margin_px)).save(out, dpi=(dpi, dpi))
    return out
