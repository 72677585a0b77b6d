"""`slotlifter calibrate ...`: print a ChArUco board; calibrate a rig from images of it."""

from __future__ import annotations

import sys
from pathlib import Path

import slotlifter_calibration

DEFAULT_BOARD = Path(slotlifter_calibration.__file__).parent / "boards" / "charuco-9x6-30mm.yaml"


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("calibrate", help="ChArUco rig calibration: print a board, calibrate a rig")
    commands = parser.add_subparsers(dest="calibrate_command", required=True, metavar="CALIBRATE_COMMAND")
    _add_board(commands)
    _add_run(commands)


def _add_board(commands) -> None:
    parser = commands.add_parser("board", help="draw a board spec as a PNG to print at true size")
    parser.add_argument("--board", default=str(DEFAULT_BOARD), help="board spec YAML (default: %(default)s)")
    parser.add_argument("--out", required=True, help="PNG file to write")
    parser.add_argument("--dpi", type=int, default=300, help="printer resolution the PNG is drawn for (default: %(default)s)")
    parser.set_defaults(func=_board)


def _add_run(commands) -> None:
    from slotlifter_calibration.calibrate import CalibrationConfig

    defaults = CalibrationConfig()
    parser = commands.add_parser("run", help="calibrate a rig from board images (a folder or a bag)")
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--images", help="folder with one sub-folder of images per camera (DIR/<camera>/<view>.png)")
    source.add_argument("--bag", help="bag with one image topic per camera (ROS 1 .bag, ROS 2 folder, .mcap, .db3)")
    parser.add_argument("--topic", action="append", default=[], metavar="CAMERA=TOPIC",
                        help="with --bag: camera name and its image topic, repeated (default: every image topic)")
    parser.add_argument("--slop", type=float, default=0.01, help="with --bag: seconds between stamps of one view (default: %(default)s)")
    parser.add_argument("--view-interval", type=float, default=0.5, help="with --bag: seconds between views used (default: %(default)s)")
    parser.add_argument("--board", default=str(DEFAULT_BOARD), help="board spec YAML (default: %(default)s)")
    parser.add_argument("--out", required=True, help="rig file to write; the report goes to <out>.calibration/")
    parser.add_argument("--name", default=defaults.rig_name, help="rig name in the file (default: %(default)s)")
    parser.add_argument("--frame-id", default=defaults.frame_id, help="world frame name (default: %(default)s)")
    parser.add_argument("--reference-camera", default=None, help="camera whose optical frame is the rig frame (default: the first)")
    parser.add_argument("--world-view", default=None, help="view id with the board lying on the table: it defines the world frame")
    parser.add_argument("--min-corners", type=int, default=defaults.min_corners, help="fewer corners reject a view (default: %(default)s)")
    parser.set_defaults(func=_run)


def _board(args) -> int:
    from slotlifter_calibration.board import BoardSpecError, load_board, write_printable

    try:
        spec = load_board(args.board)
    except BoardSpecError as error:
        print(f"bad board spec: {error}", file=sys.stderr)
        return 1
    out = write_printable(spec, args.out, dpi=args.dpi)
    width, height = spec.size_m
    print(f"wrote {out}: {spec.squares_x}x{spec.squares_y} squares, {width * 100:g} x {height * 100:g} cm at {args.dpi} dpi; "
          f"print at 100 % scale and check a square measures {spec.square_length * 1000:g} mm")
    return 0


def _run(args) -> int:
    from slotlifter_calibration.board import BoardSpecError, load_board
    from slotlifter_calibration.calibrate import CalibrationConfig, CalibrationError, calibrate_rig, detect_views
    from slotlifter_calibration.inputs import InputError, bag_images, folder_images
    from slotlifter_calibration.report import summary, write_outputs
    from slotlifter_node.transport.bag import BagError

    config = CalibrationConfig(min_corners=args.min_corners, reference_camera=args.reference_camera,
                               world_view=args.world_view, rig_name=args.name, frame_id=args.frame_id)
    try:
        spec = load_board(args.board)
        if args.images:
            images = folder_images(args.images)
            detected = detect_views(images, spec, config, total=len(images))
        else:
            topics = dict(_camera_topic(text) for text in args.topic) or None
            detected = detect_views(bag_images(args.bag, topics, args.slop, args.view_interval), spec, config)
        result = calibrate_rig(detected, spec, config)
    except (BoardSpecError, CalibrationError, InputError, BagError) as error:
        print(f"calibration failed: {error}", file=sys.stderr)
        return 1
    outputs = write_outputs(result, detected, spec, args.out)
    print(summary(result))
    print(f"wrote {outputs.rig}, camera_info for {len(outputs.camera_info)} cameras, {outputs.report} and {outputs.corners_png}")
    return 0


def _camera_topic(text: str) -> tuple[str, str]:
    camera, separator, topic = text.partition("=")
    if not separator or not camera or not topic:
        raise SystemExit(f"--topic wants CAMERA=TOPIC, got {text!r}")
    return camera, topic
