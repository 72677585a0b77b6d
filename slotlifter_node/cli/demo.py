"""`slotlifter demo`: live simulated rig -> perception node -> example grasp client, no ROS, no hardware.

Everything runs in this process over the in-process transport. Per frame set it prints the
objects found against the simulator's ground truth; it writes an MCAP file of everything the
node published (plus the camera images; open it in Foxglove), one PNG mask panel per frame set
and one PLY per object of the last frame set, and says where.
"""

from __future__ import annotations

import itertools
import sys
import threading
from pathlib import Path

import numpy as np

DEFAULT_OUT = Path("out/demo")


def add_parser(subparsers) -> None:
    from slotlifter_node.node.params import NodeParams

    parser = subparsers.add_parser("demo", help="simulated rig -> node -> grasp client, with MCAP, masks and clouds written")
    parser.add_argument("--checkpoint", default=NodeParams().checkpoint, help="model checkpoint (default: %(default)s, the shipped model)")
    parser.add_argument("--frame-sets", type=int, default=8, help="frame sets to run (default: %(default)s)")
    parser.add_argument("--rate", type=float, default=1.0, help="frame sets per second (default: %(default)s)")
    parser.add_argument("--width", type=int, default=128, help="camera image width in pixels (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="scene seed (default: %(default)s)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder (default: %(default)s)")
    parser.add_argument("--foxglove-port", type=int, default=None, help="also serve a live Foxglove WebSocket view on 127.0.0.1:PORT")
    parser.set_defaults(func=run)


def run(args) -> int:
    from tqdm import tqdm

    from slotlifter_node import messages
    from slotlifter_node.examples.grasp_client import GraspClient
    from slotlifter_node.node.build import NodeSetupError, load_node
    from slotlifter_node.node.params import NodeParams
    from slotlifter_node.node.runner import FrameSetPublisher, NodeRunner
    from slotlifter_node.transport.base import InProcessTransport, QosSettings
    from slotlifter_node.transport.foxglove import FoxgloveSink
    from slotlifter_sim.live import LiveRigConfig, LiveSimRig

    # The sync declares a camera missing once it is camera_timeout_s behind the others by stamps;
    # at the demo's slow frame rate that must span a few frame periods, or every frame set after
    # the first would be emitted as soon as its first cameras arrived.
    # The simulated cameras are RGB-D, as an OAK with stereo depth is: the node takes their depth.
    params = NodeParams(checkpoint=str(args.checkpoint), camera_timeout_s=3.0 / args.rate, depth_topic="{camera}/depth/image_rect")
    try:
        rig, pipeline = load_node(params)
    except NodeSetupError as error:
        print(f"slotlifter demo: {error}", file=sys.stderr)
        return 2
    live = LiveSimRig(rig, LiveRigConfig(rate_hz=args.rate, width=args.width, seed=args.seed, with_depth=True))
    bus = InProcessTransport()
    sink = FoxgloveSink(args.out / "demo.mcap", port=args.foxglove_port)
    node = NodeRunner(params, live.rig, pipeline, bus, extra_outputs=(sink,))
    results: dict[int, object] = {}
    lock = threading.Lock()

    def keep(message) -> None:
        scene = messages.decode_slot_object_array(message)
        with lock:
            results[scene.sequence] = scene

    bus.subscribe(params.objects_topic, messages.SLOT_OBJECT_ARRAY, QosSettings(), keep)
    GraspClient(bus, params.cloud_topic)
    publishers = [FrameSetPublisher(transport, params, live.rig.cameras) for transport in (bus, sink)]
    node.start()
    images, triggers = {}, {}
    try:
        for frame_set in tqdm(itertools.islice(live, args.frame_sets), total=args.frame_sets, desc="demo", unit="frame set"):
            images[frame_set.sequence] = {name: frame.image for name, frame in frame_set.frames.items()}
            triggers[frame_set.stamp_ns] = frame_set.sequence
            for publisher in publishers:
                publisher.publish(frame_set)
        node.core.wait_idle(timeout_s=120.0)
    finally:
        node.stop()
        sink.close()
    # the node stamps a frame set with its cameras' mean stamp: the nearest trigger is the rig's frame set
    by_rig_sequence = {triggers[min(triggers, key=lambda t: abs(t - scene.stamp_ns))]: scene for scene in results.values()}
    print_table(by_rig_sequence, live)
    panels = write_mask_panels(by_rig_sequence, images, args.out / "masks")
    clouds = write_object_clouds(by_rig_sequence[max(by_rig_sequence)], args.out / "clouds") if results else []
    print(f"\n{node.core.diagnostics().summary()}")
    print(f"MCAP (open in Foxglove): {sink.mcap_path}")
    print(f"mask panels: {len(panels)} PNG in {args.out / 'masks'}")
    print(f"object clouds of the last frame set: {len(clouds)} PLY in {args.out / 'clouds'}")
    return 0


def print_table(results: dict, live) -> None:
    """results: the rig's frame-set sequence -> SceneObjects. Per frame set: each found object, the nearest ground-truth object and how far its centre is."""
    print(f"\n{'frame set':>9} {'truth':>5} {'found':>5}   object: centroid (m) -> nearest true object, distance")
    for sequence in sorted(results):
        scene = results[sequence]
        truth = live.truth(sequence)
        centres = {obj.object_id: obj.pose[:3, 3] for obj in truth.objects}
        change = f"  (after {truth.change} of object {truth.changed_object})" if truth.change else ""
        print(f"{sequence:>9} {len(truth.objects):>5} {len(scene.objects):>5}{change}")
        for obj in scene.objects:
            nearest = min(centres, key=lambda k: np.linalg.norm(centres[k][:2] - obj.centroid[:2])) if centres else None
            distance = f"{np.linalg.norm(centres[nearest][:2] - obj.centroid[:2]) * 1000:6.1f} mm" if centres else "-"
            x, y, z = obj.centroid
            print(f"{'':>22} track {obj.track_id:3d}: ({x:+.3f}, {y:+.3f}, {z:+.3f}) -> object {nearest}, {distance}")


def write_mask_panels(results: dict, images: dict, folder: Path) -> list[Path]:
    """One PNG per frame set: camera images on top, label images (track colours) below."""
    from PIL import Image

    from slotlifter_node.messages import track_color

    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for sequence, scene in sorted(results.items()):
        cameras = [name for name in images[sequence] if name in scene.labels]
        top = np.concatenate([images[sequence][name] for name in cameras], axis=1)
        bottom = np.concatenate([_colour_labels(scene.labels[name], track_color) for name in cameras], axis=1)
        path = folder / f"frame_{sequence:04d}.png"
        Image.fromarray(np.concatenate([top, bottom], axis=0)).save(path)
        written.append(path)
    return written


def _colour_labels(labels: np.ndarray, track_color) -> np.ndarray:
    colours = np.zeros((int(labels.max()) + 1, 3), np.uint8)
    for track_id in range(1, len(colours)):
        colours[track_id] = track_color(track_id)
    return colours[labels]


def write_object_clouds(scene, folder: Path) -> list[Path]:
    """ASCII PLY (x y z red green blue) per object, metres in the scene's frame."""
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for obj in scene.objects:
        path = folder / f"frame_{scene.sequence:04d}_object_{obj.track_id:03d}.ply"
        header = ("ply\nformat ascii 1.0\n"
                  f"comment slotlifter object {obj.track_id}, frame {scene.frame_id}, metres\n"
                  f"element vertex {len(obj.points)}\nproperty float x\nproperty float y\nproperty float z\n"
                  "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n")
        rows = "".join(f"{x:.6f} {y:.6f} {z:.6f} {r} {g} {b}\n" for (x, y, z), (r, g, b) in zip(obj.points, obj.colors))
        path.write_text(header + rows)
        written.append(path)
    return written
