"""`slotlifter launch FILE.yaml`: the ROS-free launcher (a simulated or OAK rig, node, grasp client).

The launch file (see launch/sim_rig.yaml) names the transport, the node's params file plus
overrides, the simulated rig's settings and which processes to start. With `inprocess` they
all run here; with `zenoh` each runs as `slotlifter launch FILE --role ROLE` in its own process,
the node listening on `zenoh_endpoint` and the others connecting to it.
"""

from __future__ import annotations

import argparse
import dataclasses
import faulthandler
import os
import signal
import subprocess
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

import yaml

ROLES = ("sim_rig", "oak_rig", "node", "grasp_client")
DEFAULT_PROCESSES = ("sim_rig", "node", "grasp_client")
TRANSPORTS = ("inprocess", "zenoh")
ZENOH_CLOSE_TIMEOUT_S = 5.0


class LaunchFileError(ValueError):
    """The launch file is unreadable or has a bad or unknown field; names the file and field."""


@dataclass(frozen=True)
class RigSettings:
    rate_hz: float = 2.0  # frame sets per second
    width: int = 64  # image width in pixels (the rig's K is rescaled)
    frame_sets: int = 10  # how many to publish; 0 = until interrupted
    seed: int = 0  # scene seed


@dataclass(frozen=True)
class LaunchConfig:
    """A parsed launch file; `params_file` is resolved against the launch file's folder."""

    transport: str
    params_file: Path | None
    parameters: dict
    rig: RigSettings
    zenoh_endpoint: str
    processes: tuple[str, ...]
    oak: dict | None = None
    """The `oak:` section (cameras, trigger) for the `oak_rig` role; see launch/robot_oak.yaml."""

    @classmethod
    def load(cls, path: str | Path) -> "LaunchConfig":
        path = Path(path)
        try:
            content = yaml.safe_load(path.read_text()) or {}
        except (OSError, yaml.YAMLError) as error:
            raise LaunchFileError(f"{path}: cannot read launch file: {error}") from None
        known = {"transport", "params_file", "parameters", "rig", "zenoh_endpoint", "processes", "oak"}
        unknown = sorted(set(content) - known)
        if unknown:
            raise LaunchFileError(f"{path}: unknown field(s) {unknown}; known: {sorted(known)}")
        transport = content.get("transport", "inprocess")
        if transport not in TRANSPORTS:
            raise LaunchFileError(f"{path}: field 'transport': {transport!r} is not one of {list(TRANSPORTS)}")
        processes = tuple(content.get("processes", DEFAULT_PROCESSES))
        bad = [p for p in processes if p not in ROLES]
        if bad:
            raise LaunchFileError(f"{path}: field 'processes': unknown {bad}; known: {list(ROLES)}")
        rig_values = content.get("rig", {}) or {}
        rig_fields = {spec.name for spec in dataclasses.fields(RigSettings)}
        if set(rig_values) - rig_fields:
            raise LaunchFileError(f"{path}: field 'rig': unknown {sorted(set(rig_values) - rig_fields)}; known: {sorted(rig_fields)}")
        if "oak_rig" in processes and not content.get("oak"):
            raise LaunchFileError(f"{path}: process 'oak_rig' needs an 'oak' section (cameras and device ids)")
        params_file = content.get("params_file")
        return cls(transport, path.parent / params_file if params_file else None, dict(content.get("parameters", {}) or {}),
                   RigSettings(**rig_values), str(content.get("zenoh_endpoint", "tcp/127.0.0.1:7447")), processes,
                   content.get("oak"))

    def node_params(self, checkpoint: str | None):
        from slotlifter_node.node.params import NodeParams

        values = dataclasses.asdict(NodeParams.from_yaml(self.params_file)) if self.params_file else {}
        values.update(self.parameters)
        if checkpoint:
            values["checkpoint"] = checkpoint
        return NodeParams.from_mapping(values, f"launch parameters ({self.params_file or 'no params file'} + overrides)")


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("launch", help="run the simulated rig, the node and the grasp client without ROS")
    parser.add_argument("file", help="launch YAML, e.g. launch/sim_rig.yaml")
    parser.add_argument("--checkpoint", help="model checkpoint (overrides the node parameter 'checkpoint')")
    parser.add_argument("--transport", choices=TRANSPORTS, help="override the file's transport")
    parser.add_argument("--frame-sets", type=int, help="override rig.frame_sets")
    parser.add_argument("--role", choices=ROLES, help=argparse.SUPPRESS)  # one process of a zenoh launch
    parser.set_defaults(func=run)


def run(args) -> int:
    from slotlifter_node.node.build import NodeSetupError
    from slotlifter_node.node.params import ParamsError

    try:
        config = LaunchConfig.load(args.file)
        if args.transport:
            config = dataclasses.replace(config, transport=args.transport)
        if args.frame_sets is not None:
            config = dataclasses.replace(config, rig=dataclasses.replace(config.rig, frame_sets=args.frame_sets))
        params = config.node_params(args.checkpoint)
        if args.role:
            return run_role(args.role, config, params)
        if config.transport == "zenoh":
            return run_processes(args, config)
        return run_in_process(config, params)
    except (LaunchFileError, ParamsError, NodeSetupError) as error:
        print(f"slotlifter launch: {error}", file=sys.stderr)
        return 2


def run_in_process(config: LaunchConfig, params) -> int:
    from slotlifter_node.transport.base import InProcessTransport

    bus = InProcessTransport()
    node = start_node(params, bus) if "node" in config.processes else None
    if "grasp_client" in config.processes:
        start_grasp_client(params, bus)
    try:
        if "sim_rig" in config.processes:
            publish_sim_rig(config.rig, params, bus)
        if "oak_rig" in config.processes:
            publish_oak_rig(config.oak, params, bus)
        if node is not None:
            node.core.wait_idle(timeout_s=60.0)
    except KeyboardInterrupt:
        pass
    finally:
        if node is not None:
            node.stop()
            print(f"[node] {node.core.diagnostics().summary()}")
    return 0


def run_processes(args, config: LaunchConfig) -> int:
    """One child per role; the node first (it listens), then the rest; stop when the rig is done."""
    # children run this module directly, so that they need no other subcommand's imports
    base = [sys.executable, "-m", "slotlifter_node.cli.launch", args.file, "--transport", "zenoh"]
    if args.checkpoint:
        base += ["--checkpoint", args.checkpoint]
    if args.frame_sets is not None:
        base += ["--frame-sets", str(args.frame_sets)]
    ordered = [role for role in ("node", "grasp_client", "sim_rig", "oak_rig") if role in config.processes]
    children = {role: subprocess.Popen([*base, "--role", role]) for role in ordered}
    try:
        if "sim_rig" in children:
            children["sim_rig"].wait()
        else:
            threading.Event().wait()
    except KeyboardInterrupt:
        pass
    finally:
        for child in children.values():
            if child.poll() is None:
                child.send_signal(signal.SIGINT)
        for role, child in children.items():
            try:
                child.wait(timeout=30)
            except subprocess.TimeoutExpired:
                print(f"slotlifter launch: {role} did not stop within 30 s of Ctrl-C; killing it", file=sys.stderr)
                child.kill()
                child.wait()
    return max((child.returncode or 0 for child in children.values()), default=0)


def run_role(role: str, config: LaunchConfig, params) -> int:
    """One role of a zenoh launch, in this process; runs until done or interrupted."""
    # the launcher stops its children with SIGINT; a launcher started in the background (nohup,
    # `&` in a script) passes SIGINT on as ignored, and Python then never raises KeyboardInterrupt
    signal.signal(signal.SIGINT, _interrupted)
    # children share the launcher's stdout, often a pipe: line by line, so that a child killed
    # later has lost nothing it printed
    sys.stdout.reconfigure(line_buffering=True)
    from slotlifter_node.transport.zenoh import ZenohTransport

    endpoint = (config.zenoh_endpoint,)
    transport = ZenohTransport(f"slotlifter_{role}", listen=endpoint) if role == "node" else ZenohTransport(f"slotlifter_{role}", listen=(), connect=endpoint)
    try:
        status = _serve_role(role, config, params, transport)
    finally:
        closed = _closed_within(transport, ZENOH_CLOSE_TIMEOUT_S)
    if not closed:
        print(f"[{role}] the Zenoh session did not close within {ZENOH_CLOSE_TIMEOUT_S:.0f} s; exiting without it",
              file=sys.stderr, flush=True)
        os._exit(status)  # a normal exit would wait on the wedged session again
    return status


def _serve_role(role: str, config: LaunchConfig, params, transport) -> int:
    from slotlifter_node import messages

    if role == "node":
        node = start_node(params, transport)
        try:
            threading.Event().wait()
        except KeyboardInterrupt:
            node.core.wait_idle(timeout_s=10.0)  # finish what the rig already sent
            node.stop()
            print(f"[node] {node.core.diagnostics().summary()}")
    elif role == "grasp_client":
        start_grasp_client(params, transport)
        try:
            threading.Event().wait()
        except KeyboardInterrupt:
            pass
    else:
        from slotlifter_node.node.build import load_node_rig

        topic = params.image_topic.format(camera=load_node_rig(params).camera_names[0])
        if not transport.wait_for_subscriber(topic, messages.IMAGE, timeout_s=120.0):
            print(f"[sim_rig] nobody subscribed to {topic} within 120 s", file=sys.stderr)
            return 1
        if role == "oak_rig":
            publish_oak_rig(config.oak, params, transport)
        else:
            publish_sim_rig(config.rig, params, transport)
    return 0


def _closed_within(transport, timeout_s: float) -> bool:
    """Close the transport; False if that has not finished within timeout_s.

    Why a deadline: Zenoh's teardown can wedge (its issues report closes that block while the
    runtime is busy with a peer that is going away, as every peer of a launch does at once), and
    a role whose work is done should exit, not hang until the launcher kills it."""
    closing = threading.Thread(target=transport.close, name="transport-close", daemon=True)
    closing.start()
    closing.join(timeout_s)
    return not closing.is_alive()


def _interrupted(signum, frame) -> None:
    """SIGINT: raise KeyboardInterrupt, and should this process still run 20 s later (the
    launcher kills it at 30 s), print every thread's stack to stderr, to show where it hung."""
    faulthandler.dump_traceback_later(20.0)
    raise KeyboardInterrupt


def start_node(params, transport):
    from slotlifter_node.node.build import load_node
    from slotlifter_node.node.runner import NodeRunner

    rig, pipeline = load_node(params)
    runner = NodeRunner(params, rig, pipeline, transport)
    runner.start()
    return runner


def start_grasp_client(params, transport):
    from slotlifter_node.examples.grasp_client import GraspClient

    return GraspClient(transport, params.cloud_topic)


def publish_sim_rig(settings: RigSettings, params, transport) -> None:
    """Run the live simulated rig in real time, publishing as camera drivers would."""
    import itertools

    from tqdm import tqdm

    from slotlifter_node.node.build import load_node_rig
    from slotlifter_node.node.runner import FrameSetPublisher
    from slotlifter_sim.live import LiveRigConfig, LiveSimRig

    rig = load_node_rig(params)
    with_depth = bool(params.depth_topic)  # an RGB-D rig when the node listens for depth
    live = LiveSimRig(rig, LiveRigConfig(rate_hz=settings.rate_hz, width=settings.width, seed=settings.seed, with_depth=with_depth))
    publisher = FrameSetPublisher(transport, params, live.rig.cameras)
    frame_sets = itertools.islice(live, settings.frame_sets) if settings.frame_sets else iter(live)
    for frame_set in tqdm(frame_sets, total=settings.frame_sets or None, desc="sim rig", unit="frame set"):
        publisher.publish(frame_set)


def publish_oak_rig(oak_section: dict, params, transport) -> None:
    """Serve the real OAK cameras (and trigger board) until Ctrl-C, publishing as camera drivers would."""
    from slotlifter_calibration.oak import serve_oak_rig, source_config_from_mapping

    from slotlifter_node.node.build import load_node_rig
    from slotlifter_node.node.runner import FrameSetPublisher

    try:
        source, trigger = source_config_from_mapping(oak_section, "launch file: oak")
    except ValueError as error:
        raise LaunchFileError(str(error)) from None
    rig = load_node_rig(params)
    publisher = FrameSetPublisher(transport, params, rig.cameras)
    stop = threading.Event()
    try:
        serve_oak_rig(rig, source, trigger, publisher.publish, lambda status: print(f"[oak] {status}"), stop)
    except KeyboardInterrupt:
        stop.set()


def main(argv: list[str] | None = None) -> int:
    """`python -m slotlifter_node.cli.launch FILE ...`, the same as `slotlifter launch FILE ...`."""
    parser = argparse.ArgumentParser(prog="slotlifter")
    add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["launch", *(sys.argv[1:] if argv is None else argv)])
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
