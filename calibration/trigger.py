"""Hardware trigger over a serial line: the trigger board's protocol, a robust reader, a clock.

A trigger board fires the cameras' sync inputs and, for every pulse, writes one ASCII line:

    $TRIG,<counter>,<board_time_us>*<checksum>\\r\\n

    counter        decimal, 0 after the board boots, +1 per pulse (wraps at 2**32)
    board_time_us  decimal microseconds of the board's clock at the pulse's rising edge
    checksum       two hex digits: XOR of every byte between '$' and '*' (the NMEA 0183 rule)

e.g. `$TRIG,42,1234567*3E`. Other sentences with a valid checksum (a board may announce itself
with `$BOOT,...`) are counted and ignored. 115200 baud, 8N1 by default.

The reader survives what a USB-serial link does: lines cut across reads, garbage bytes (line
noise, a boot banner), and the port vanishing and coming back (a replugged cable); it reopens
the port by name, so point it at a stable name such as /dev/serial/by-id/...

`TriggerClock` turns pulses into frame stamps: the board's clock is mapped onto host time by the
smallest host-minus-board offset seen over a window of recent pulses (serial latency only ever
adds delay, so the minimum is the best estimate), and every frame captured near a pulse gets
that pulse's stamp, fixed when the pulse arrives, so that all frames of one pulse share it.
"""

from __future__ import annotations

import collections
import re
import threading
import time
from dataclasses import dataclass
from typing import Callable

MAX_LINE_BYTES = 96  # a TRIG line is at most ~40 bytes; anything longer without a newline is noise
COUNTER_MODULUS = 2**32
_SENTENCE = re.compile(rb"\$([A-Z]+),([ -~]*)\*([0-9A-Fa-f]{2})")


@dataclass(frozen=True)
class TriggerPulse:
    """One pulse as the board reported it; received_ns: host time the line was read (ns)."""

    counter: int
    board_time_us: int
    received_ns: int


@dataclass(frozen=True)
class ParserStats:
    """Counts of what the parser has seen since it was made."""

    pulses: int
    rejected_lines: int  # bad checksum, bad fields, or noise
    ignored_sentences: int  # valid sentences other than TRIG
    discarded_bytes: int  # bytes thrown away without a line end (over-long noise, cut lines)


def checksum(body: bytes) -> int:
    """XOR of the bytes between '$' and '*'."""
    value = 0
    for byte in body:
        value ^= byte
    return value


def format_pulse_line(counter: int, board_time_us: int) -> bytes:
    """The line a trigger board sends for one pulse (the protocol's reference encoder)."""
    body = f"TRIG,{counter % COUNTER_MODULUS},{board_time_us}".encode("ascii")
    return b"$" + body + b"*" + f"{checksum(body):02X}".encode("ascii") + b"\r\n"


class TriggerLineParser:
    """Incremental parser: feed it bytes as they come, get back the complete, valid pulses."""

    def __init__(self) -> None:
        self._buffer = bytearray()
        self._pulses = self._rejected = self._ignored = self._discarded = 0

    def feed(self, data: bytes, received_ns: int) -> list[TriggerPulse]:
        self._buffer += data
        pulses = []
        while (end := self._buffer.find(b"\n")) >= 0:
            line = bytes(self._buffer[:end])
            del self._buffer[: end + 1]
            pulse = self._parse_line(line, received_ns)
            if pulse is not None:
                pulses.append(pulse)
        if len(self._buffer) > MAX_LINE_BYTES:
            # keep a sentence that may still be arriving; drop the noise in front of it
            start = self._buffer.rfind(b"$")
            keep_from = start if start >= 0 and len(self._buffer) - start <= MAX_LINE_BYTES else len(self._buffer)
            self._discarded += keep_from
            del self._buffer[:keep_from]
        return pulses

    def reset(self) -> None:
        """Forget a partial line (after a reconnect the rest of it will never come)."""
        self._discarded += len(self._buffer)
        self._buffer.clear()

    @property
    def stats(self) -> ParserStats:
        return ParserStats(self._pulses, self._rejected, self._ignored, self._discarded)

    def _parse_line(self, line: bytes, received_ns: int) -> TriggerPulse | None:
        line = line.strip()
        if not line:
            return None
        # garbage in front of a sentence (noise, a cut-off line) ends at the last '$'
        start = line.rfind(b"$")
        self._discarded += max(start, 0)
        match = _SENTENCE.fullmatch(line[start:]) if start >= 0 else None
        if match is None or checksum(match.group(0)[1 : match.start(3) - 1]) != int(match.group(3), 16):
            self._rejected += 1
            return None
        if match.group(1) != b"TRIG":
            self._ignored += 1
            return None
        fields = match.group(2).split(b",")
        if len(fields) != 2 or not all(field.isdigit() for field in fields):
            self._rejected += 1
            return None
        self._pulses += 1
        return TriggerPulse(int(fields[0]) % COUNTER_MODULUS, int(fields[1]), received_ns)


@dataclass(frozen=True)
class TriggerStatus:
    """What the reader reports when the link changes state.

    connected: whether the port is open now; message: why it changed (names the port);
    reconnects: successful re-opens after a loss.
    """

    port: str
    connected: bool
    message: str
    reconnects: int
    parser: ParserStats


class TriggerReader:
    """Reads the trigger board's port in a thread and hands every pulse to `on_pulse`.

    port: a device path or any pyserial URL (`loop://` in tests). The port is reopened every
    `reconnect_interval_s` after it fails until `stop()`; each change is reported to `on_status`.
    """

    def __init__(self, port: str, on_pulse: Callable[[TriggerPulse], None],
                 on_status: Callable[[TriggerStatus], None] = lambda status: None,
                 baudrate: int = 115200, reconnect_interval_s: float = 0.5) -> None:
        self.port_name = port
        self._on_pulse, self._on_status = on_pulse, on_status
        self._baudrate, self._reconnect_interval_s = baudrate, reconnect_interval_s
        self._parser = TriggerLineParser()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._reconnects = 0
        self.serial = None  # the open pyserial port, while connected

    def start(self) -> "TriggerReader":
        self._thread = threading.Thread(target=self._run, name=f"trigger-{self.port_name}", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)

    @property
    def stats(self) -> ParserStats:
        return self._parser.stats

    def _run(self) -> None:
        import serial

        opened_before = False
        while not self._stop.is_set():
            try:
                self.serial = serial.serial_for_url(self.port_name, baudrate=self._baudrate, timeout=0.05)
            except (serial.SerialException, OSError) as error:
                self._report(False, f"cannot open trigger port {self.port_name}: {error}")
                self._stop.wait(self._reconnect_interval_s)
                continue
            self._reconnects += opened_before
            opened_before = True
            self._report(True, f"trigger port {self.port_name} open")
            self._read_until_failure(serial.SerialException)
            self._parser.reset()
            self.serial.close()
            self.serial = None

    def _read_until_failure(self, serial_error: type[Exception]) -> None:
        while not self._stop.is_set():
            try:
                data = self.serial.read(max(1, self.serial.in_waiting))
            except (serial_error, OSError, TypeError, AttributeError) as error:
                # pyserial raises TypeError/AttributeError when the port was closed under a read
                self._report(False, f"trigger port {self.port_name} lost: {error}")
                self._stop.wait(self._reconnect_interval_s)
                return
            for pulse in self._parser.feed(data, time.time_ns()):
                self._on_pulse(pulse)

    def _report(self, connected: bool, message: str) -> None:
        self._on_status(TriggerStatus(self.port_name, connected, message, self._reconnects, self._parser.stats))


@dataclass(frozen=True)
class TriggerStamp:
    """The shared stamp of one pulse: counter as the board sent it, stamp_ns in host time."""

    counter: int
    stamp_ns: int


@dataclass(frozen=True)
class ClockStats:
    pulses: int
    missed_pulses: int  # gaps in the counter: pulses whose line never arrived
    board_restarts: int  # the counter or the board clock went backwards


class TriggerClock:
    """Maps pulses to host time and frames to pulses; thread-safe (readers and cameras call it).

    offset_window: pulses over which the host-minus-board offset minimum is taken.
    match_tolerance_ns: how far a frame's capture stamp may lie from its pulse (exposure delay,
        the camera's own clock error); keep it under half the trigger period.
    history: pulses kept for matching frames that arrive late.
    """

    def __init__(self, offset_window: int = 64, match_tolerance_ns: int = 10_000_000, history: int = 256) -> None:
        if offset_window < 1 or history < 1 or match_tolerance_ns <= 0:
            raise ValueError("TriggerClock: offset_window, history and match_tolerance_ns must be positive")
        self.match_tolerance_ns = match_tolerance_ns
        self._offsets: collections.deque[int] = collections.deque(maxlen=offset_window)
        self._stamps: collections.deque[TriggerStamp] = collections.deque(maxlen=history)
        self._last: TriggerPulse | None = None
        self._pulses = self._missed = self._restarts = 0
        self._lock = threading.Lock()

    def add_pulse(self, pulse: TriggerPulse) -> TriggerStamp:
        with self._lock:
            self._track_counter(pulse)
            self._offsets.append(pulse.received_ns - pulse.board_time_us * 1000)
            stamp = TriggerStamp(pulse.counter, pulse.board_time_us * 1000 + min(self._offsets))
            self._stamps.append(stamp)
            return stamp

    def stamp_for(self, capture_ns: int) -> TriggerStamp | None:
        """The pulse nearest to a frame's capture time, or None if none is within tolerance."""
        with self._lock:
            nearest = min(self._stamps, key=lambda stamp: abs(stamp.stamp_ns - capture_ns), default=None)
        if nearest is None or abs(nearest.stamp_ns - capture_ns) > self.match_tolerance_ns:
            return None
        return nearest

    @property
    def stats(self) -> ClockStats:
        with self._lock:
            return ClockStats(self._pulses, self._missed, self._restarts)

    def _track_counter(self, pulse: TriggerPulse) -> None:
        self._pulses += 1
        last, self._last = self._last, pulse
        if last is None:
            return
        step = (pulse.counter - last.counter) % COUNTER_MODULUS
        if pulse.board_time_us < last.board_time_us or step == 0 or step > COUNTER_MODULUS // 2:
            # a rebooted board restarts its clock: offsets measured against the old one are void
            self._restarts += 1
            self._offsets.clear()
            self._stamps.clear()
        else:
            self._missed += step - 1
