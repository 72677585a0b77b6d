"""Recorded bags in and result bags out, through `rosbags` (no ROS install).

Reading (`BagReader`): ROS 2 bags with sqlite3 or mcap storage (a folder with metadata.yaml, or
a single .mcap/.db3 file) and ROS 1 .bag files, all through rosbags' AnyReader. Every failure
(truncated or corrupt file, unknown message type, undecodable message) becomes a `BagError`
naming the file and, where there is one, the topic.

Writing (`ResultBagWriter`): a ROS 2 bag, mcap (default) or sqlite3, as a *split bag*: a series
of segment files in one folder, each closed and listed in metadata.yaml as soon as it is full.
That is how a killed replay still leaves a valid bag holding everything up to the last closed
segment: an unclosed mcap has no summary and an unlisted file is invisible to every reader.
Segments only close between frame sets, so a frame set's results are never split. The message
definitions come from the typestore and are embedded in every segment (mcap schemas, db3
message_definitions), so other tools decode the custom slotlifter types without our package.
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Collection, Iterator
from dataclasses import dataclass
from pathlib import Path

import yaml

STORAGE_SUFFIX = {"mcap": ".mcap", "sqlite3": ".db3"}
_PARTIAL_DIR = ".partial"  # the segment being written; never listed in metadata.yaml


class BagError(RuntimeError):
    """A bag that cannot be read or written; the message names the file and the topic."""


@dataclass(frozen=True)
class TopicSummary:
    """One topic of a bag. Stamps are the bag's receive (log) times, ns."""

    name: str
    msgtype: str
    count: int
    first_ns: int
    last_ns: int

    @property
    def rate_hz(self) -> float:
        """Mean message rate, 0 when there are fewer than two messages."""
        span = self.last_ns - self.first_ns
        return (self.count - 1) * 1e9 / span if self.count > 1 and span > 0 else 0.0


@dataclass(frozen=True)
class BagMessage:
    """One message: `message` is rosbags' plain dataclass for `msgtype`, `rawdata` its bytes
    as stored (CDR in ROS 2 bags, ROS 1 serialisation in ROS 1 bags)."""

    topic: str
    msgtype: str
    log_time_ns: int
    message: object
    rawdata: bytes


def bag_paths(path: Path) -> list[Path]:
    """What AnyReader wants for `path`: the folder of a ROS 2 bag, a single .mcap/.db3/.bag file."""
    if path.is_dir() and not (path / "metadata.yaml").exists():
        files = sorted(p for p in path.iterdir() if p.suffix in (".mcap", ".db3"))
        if len(files) != 1:
            raise BagError(f"{path}: a bag folder needs a metadata.yaml (or exactly one .mcap/.db3 file), found {[f.name for f in files]}")
        return files
    if not path.exists():
        raise BagError(f"{path}: no such bag")
    if path.is_file() and path.suffix not in (".mcap", ".db3", ".bag"):
        raise BagError(f"{path}: not a bag file (expected .mcap, .db3 or .bag, or a ROS 2 bag folder)")
    return [path]


class BagReader:
    """An open input bag. Use as a context manager.

    default_typestore: types for bags that embed no definitions (old sqlite3 bags); bags that
        embed them (mcap, ROS 1, rosbags-written db3) are decoded with their own.
    """

    def __init__(self, path: str | Path, default_typestore) -> None:
        from rosbags.highlevel import AnyReader

        self.path = Path(path)
        try:
            self._reader = AnyReader(bag_paths(self.path), default_typestore=default_typestore)
            self._reader.open()
        except BagError:
            raise
        except Exception as error:  # rosbags raises several unrelated error types for bad files
            raise BagError(f"{self.path}: cannot open the bag ({type(error).__name__}: {error}); it is truncated, corrupt or not a bag") from None

    def __enter__(self) -> "BagReader":
        return self

    def __exit__(self, *exc_info) -> None:
        self._reader.close()

    @property
    def ros_version(self) -> int:
        return 2 if self._reader.is2 else 1

    @property
    def typestore(self):
        """The types the bag's messages decode with (its own definitions where it has them)."""
        return self._reader.typestore

    def topic_types(self) -> dict[str, str]:
        return {name: info.msgtype for name, info in self._reader.topics.items()}

    def message_counts(self) -> dict[str, int]:
        """Messages per topic, from the bag's index (reads no messages)."""
        return {name: info.msgcount for name, info in self._reader.topics.items()}

    def summarize(self) -> tuple[TopicSummary, ...]:
        """Counts and log-time spans per topic (reads every record, decodes none)."""
        first: dict[str, int] = {}
        last: dict[str, int] = {}
        counts: dict[str, int] = {}
        for connection, log_time, _ in self._raw(self._reader.connections):
            first.setdefault(connection.topic, log_time)
            last[connection.topic] = log_time
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
        types = self.topic_types()
        return tuple(TopicSummary(name, types[name], counts.get(name, 0), first.get(name, 0), last.get(name, 0)) for name in sorted(types))

    def messages(self, topics: Collection[str], start_ns: int | None = None) -> Iterator[BagMessage]:
        """Deserialised messages of `topics` in log-time order, from `start_ns` on."""
        known = self.topic_types()
        if missing := sorted(set(topics) - set(known)):
            raise BagError(f"{self.path}: no topic {missing} in the bag; it has {sorted(known)}")
        for topic in topics:
            if known[topic] not in self.typestore.fielddefs:
                raise BagError(f"{self.path}: topic {topic} has type {known[topic]}, whose definition the bag does not embed and rosbags does not know")
        connections = [c for c in self._reader.connections if c.topic in topics]
        for connection, log_time, rawdata in self._raw(connections, start_ns):
            try:
                message = self._reader.deserialize(rawdata, connection.msgtype)
            except Exception as error:
                raise BagError(f"{self.path}: message at {log_time} ns on {connection.topic} ({connection.msgtype}) does not decode: {error}") from None
            yield BagMessage(connection.topic, connection.msgtype, log_time, message, rawdata)

    def _raw(self, connections, start_ns: int | None = None):
        try:
            yield from self._reader.messages(connections, start=start_ns)
        except BagError:
            raise
        except Exception as error:
            raise BagError(f"{self.path}: the bag is corrupt past this point ({type(error).__name__}: {error})") from None


@dataclass(frozen=True)
class SegmentPolicy:
    """When the writer closes a segment (at the next frame-set boundary)."""

    max_frame_sets: int = 50
    """Frame sets per segment."""
    max_seconds: float = 5.0
    """Wall-clock seconds a segment stays open: bounds the work a SIGKILL can lose."""


class ResultBagWriter:
    """A ROS 2 split bag written segment by segment (see the module docstring).

    path: the bag folder; must not exist unless `resume` is True, in which case the closed
        segments are kept and the unfinished one (if a crash left one) is discarded.
    typestore: rosbags typestore holding every type written (standard and custom ones).
    storage: "mcap" or "sqlite3".
    """

    def __init__(self, path: str | Path, typestore, *, storage: str = "mcap", policy: SegmentPolicy = SegmentPolicy(), resume: bool = False) -> None:
        if storage not in STORAGE_SUFFIX:
            raise BagError(f"{path}: storage must be one of {sorted(STORAGE_SUFFIX)}, got {storage!r}")
        self.path = Path(path)
        self.storage = storage
        self.policy = policy
        self._typestore = typestore
        self._topics: dict[str, tuple[str, object]] = {}  # topic -> (msgtype, typestore)
        self._segments: list[dict] = []  # metadata of the closed segments
        self._writer = None
        self._connections: dict[str, object] = {}
        self._frame_set: list[tuple[str, int, bytes | memoryview]] = []
        self._frame_sets_in_segment = 0
        self._segment_opened_at = 0.0
        if resume and self.path.exists():
            self._segments = self._load_closed_segments()
            shutil.rmtree(self.path / _PARTIAL_DIR, ignore_errors=True)
        elif self.path.exists():
            raise BagError(f"{self.path}: output exists already (use --resume to continue it, or choose another --out)")
        else:
            self.path.mkdir(parents=True)

    def add_topic(self, topic: str, msgtype: str, typestore=None) -> None:
        """Declare an output topic; `typestore` overrides the writer's (pass-through of inputs)."""
        self._topics.setdefault(topic, (msgtype, typestore or self._typestore))
        if self._writer is not None and topic not in self._connections:
            self._add_connection(topic)

    def write(self, topic: str, stamp_ns: int, message) -> None:
        """Queue a message of the current frame set (written by `end_frame_set`)."""
        msgtype, typestore = self._topics[topic]
        self.write_serialized(topic, stamp_ns, typestore.serialize_cdr(message, msgtype))

    def write_serialized(self, topic: str, stamp_ns: int, data: bytes | memoryview) -> None:
        """Queue CDR bytes as they are (pass-through of input messages)."""
        if topic not in self._topics:
            raise BagError(f"{self.path}: topic {topic} was not declared with add_topic")
        self._frame_set.append((topic, int(stamp_ns), data))

    def end_frame_set(self) -> None:
        """Write the frame set's messages; close the segment if it is full.

        Queuing until here means an interrupted frame set leaves nothing behind, so that a
        resumed replay never writes a frame set's results twice.
        """
        if self._writer is None:
            self._open_segment()
        for topic, stamp_ns, data in self._frame_set:
            self._writer.write(self._connections[topic], stamp_ns, data)
        self._frame_set = []
        self._frame_sets_in_segment += 1
        full = self._frame_sets_in_segment >= self.policy.max_frame_sets
        old = time.monotonic() - self._segment_opened_at >= self.policy.max_seconds
        if self._writer is not None and (full or old):
            self._close_segment()

    def close(self) -> None:
        """Close the open segment; messages of an unfinished frame set are dropped."""
        if self._writer is not None:
            self._close_segment()
        shutil.rmtree(self.path / _PARTIAL_DIR, ignore_errors=True)
        if not self._segments:
            self._write_metadata()  # a valid, empty bag rather than a folder readers reject

    # --- segments ---

    def _open_segment(self) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        name = f"{self.path.name}_{len(self._segments)}"
        folder = self.path / _PARTIAL_DIR / name
        shutil.rmtree(folder, ignore_errors=True)
        folder.parent.mkdir(exist_ok=True)
        plugin = StoragePlugin.MCAP if self.storage == "mcap" else StoragePlugin.SQLITE3
        self._writer = Writer(folder, version=9, storage_plugin=plugin)
        self._writer.open()
        self._connections = {}
        for topic in self._topics:
            self._add_connection(topic)
        self._frame_sets_in_segment = 0
        self._segment_opened_at = time.monotonic()

    def _add_connection(self, topic: str) -> None:
        msgtype, typestore = self._topics[topic]
        self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=typestore)

    def _close_segment(self) -> None:
        writer, self._writer = self._writer, None
        writer.close()
        folder = writer.path
        segment_file = folder / f"{folder.name}{STORAGE_SUFFIX[self.storage]}"
        segment_file.replace(self.path / segment_file.name)
        self._segments.append(yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"])
        shutil.rmtree(folder)
        self._write_metadata()

    def _write_metadata(self) -> None:
        """metadata.yaml listing every closed segment, replaced atomically."""
        starts = [s["starting_time"]["nanoseconds_since_epoch"] for s in self._segments if s["message_count"]]
        ends = [s["starting_time"]["nanoseconds_since_epoch"] + s["duration"]["nanoseconds"] for s in self._segments if s["message_count"]]
        topics: dict[tuple[str, str], dict] = {}
        for segment in self._segments:
            for entry in segment["topics_with_message_count"]:
                key = (entry["topic_metadata"]["name"], entry["topic_metadata"]["type"])
                merged = topics.setdefault(key, {"topic_metadata": entry["topic_metadata"], "message_count": 0})
                merged["message_count"] += entry["message_count"]
        info = {
            "version": 9,
            "storage_identifier": self.storage,
            "relative_file_paths": [p for s in self._segments for p in s["relative_file_paths"]],
            "duration": {"nanoseconds": max(ends) - min(starts) if starts else 0},
            "starting_time": {"nanoseconds_since_epoch": min(starts) if starts else 0},
            "message_count": sum(s["message_count"] for s in self._segments),
            "topics_with_message_count": list(topics.values()),
            "compression_format": "",
            "compression_mode": "",
            "files": [f for s in self._segments for f in s["files"]],
            "custom_data": None,
            "ros_distro": "rosbags",
        }
        temporary = self.path / "metadata.yaml.tmp"
        temporary.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False))
        temporary.replace(self.path / "metadata.yaml")

    def _load_closed_segments(self) -> list[dict]:
        metadata_file = self.path / "metadata.yaml"
        if not metadata_file.exists():
            return []  # killed before the first segment closed: nothing to keep
        info = yaml.safe_load(metadata_file.read_text())["rosbag2_bagfile_information"]
        if info["storage_identifier"] != self.storage:
            raise BagError(f"{self.path}: cannot resume a {info['storage_identifier']} bag as {self.storage}")
        return [self._segment_from_file_entry(info, entry) for entry in info["files"]]

    @staticmethod
    def _segment_from_file_entry(info: dict, entry: dict) -> dict:
        """Per-segment metadata rebuilt from the merged file, so that merging stays one function.

        Per-topic counts of old segments are kept on the first one; only their sums are used.
        """
        first = entry is info["files"][0]
        topics = [dict(t, message_count=t["message_count"] if first else 0) for t in info["topics_with_message_count"]]
        return {
            "relative_file_paths": [entry["path"]],
            "starting_time": entry["starting_time"],
            "duration": entry["duration"],
            "message_count": entry["message_count"],
            "topics_with_message_count": topics,
            "files": [entry],
        }
