"""The trigger protocol, parser, reader (over pyserial's loop:// and a real pseudo-terminal) and clock."""

from __future__ import annotations

import os
import queue
import time
import tty


from slotlifter_calibration.trigger import (
    TriggerClock, TriggerLineParser, TriggerPulse, TriggerReader, checksum, format_pulse_line,
)


def test_reference_line_matches_the_documented_example():
    assert format_pulse_line(42, 1234567) == b"$TRIG,42,1234567*3E\r\n"


def test_parser_joins_lines_cut_at_every_byte():
    stream = b"".join(format_pulse_line(counter, 1000 * counter) for counter in range(5))
    parser = TriggerLineParser()
    pulses = [pulse for byte in stream for pulse in parser.feed(bytes([byte]), received_ns=7)]
    assert [(p.counter, p.board_time_us, p.received_ns) for p in pulses] == [(c, 1000 * c, 7) for c in range(5)]
    assert parser.stats.rejected_lines == 0


def test_parser_skips_garbage_bad_checksums_and_other_sentences():
    good = format_pulse_line(3, 3000)
    corrupted = format_pulse_line(4, 4000).replace(b"4000", b"4001")
    boot = b"$BOOT,fw-1.2*%02X\r\n" % checksum(b"BOOT,fw-1.2")
    noise = bytes(byte for byte in range(256) if byte != ord("\n")) * 2  # 510 bytes without a line end
    stream = noise + b"$TRIG,9,9" + good + corrupted + boot + b"\x00\xff" + format_pulse_line(5, 5000)
    parser = TriggerLineParser()
    pulses = [pulse for start in range(0, len(stream), 64) for pulse in parser.feed(stream[start:start + 64], 0)]
    assert [p.counter for p in pulses] == [3, 5]
    assert parser.stats.rejected_lines == 1  # the corrupted line
    assert parser.stats.ignored_sentences == 1  # BOOT
    assert parser.stats.discarded_bytes == len(noise) + len(b"$TRIG,9,9") + 2


def test_overlong_noise_does_not_grow_the_buffer():
    parser = TriggerLineParser()
    for _ in range(100):
        parser.feed(b"x" * 1000, received_ns=0)
    assert len(parser._buffer) <= 96
    assert parser.feed(b"\n" + format_pulse_line(1, 1), received_ns=0)[0].counter == 1


def test_clock_gives_frames_of_one_pulse_one_stamp_and_counts_gaps():
    clock = TriggerClock(match_tolerance_ns=5_000_000)
    host_offset_ns = 1_700_000_000_000_000_000
    period_us = 33_333
    latencies_ns = [900_000, 300_000, 2_000_000, 100_000, 700_000]
    stamps = []
    for index, latency in zip([0, 1, 2, 4, 5], latencies_ns):  # pulse 3's line was lost
        board_us = 5_000_000 + index * period_us
        stamps.append(clock.add_pulse(TriggerPulse(index, board_us, host_offset_ns + board_us * 1000 + latency)))
    assert clock.stats.missed_pulses == 1
    # the offset estimate only improves (minimum latency so far), so the error of the last stamp
    # is the smallest latency seen
    assert stamps[-1].stamp_ns - (host_offset_ns + (5_000_000 + 5 * period_us) * 1000) == 100_000
    # three cameras expose a few ms apart around pulse 4
    exposures = [stamps[3].stamp_ns + delta for delta in (-2_000_000, 500_000, 3_000_000)]
    matched = {clock.stamp_for(capture) for capture in exposures}
    assert matched == {stamps[3]}
    assert clock.stamp_for(stamps[3].stamp_ns + period_us * 500) is None  # half-way between pulses


def test_clock_resyncs_after_a_board_restart():
    clock = TriggerClock()
    clock.add_pulse(TriggerPulse(100, 9_000_000, 10_000_000_000))
    restarted = clock.add_pulse(TriggerPulse(0, 1_000, 11_000_000_000))
    assert clock.stats.board_restarts == 1
    assert restarted.stamp_ns == 11_000_000_000  # the old board clock's offset is gone


def _collect(reader_port: str, **kwargs):
    pulses, statuses = queue.Queue(), queue.Queue()
    reader = TriggerReader(reader_port, pulses.put, statuses.put, reconnect_interval_s=0.05, **kwargs)
    return reader, pulses, statuses


def _next(items: queue.Queue, predicate=lambda item: True, timeout_s: float = 5.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            item = items.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            break
        if predicate(item):
            return item
    raise AssertionError("timed out waiting for the reader")


def test_reader_over_pyserial_loopback_reconnects_after_the_port_fails():
    reader, pulses, statuses = _collect("loop://")
    reader.start()
    try:
        _next(statuses, lambda status: status.connected)
        reader.serial.write(format_pulse_line(1, 100) + b"$TRIG,2,2")  # second line cut by the failure
        assert _next(pulses).counter == 1
        time.sleep(0.1)
        reader.serial.close()  # the port dies under the reader (cable pulled)
        lost = _next(statuses, lambda status: not status.connected)
        assert "loop://" in lost.message
        reopened = _next(statuses, lambda status: status.connected)
        assert reopened.reconnects == 1
        reader.serial.write(b"00*00\r\n" + format_pulse_line(3, 300))  # rest of the cut line, then a pulse
        assert _next(pulses).counter == 3
        assert reader.stats.pulses == 2
    finally:
        reader.stop()


def _pty_pair(link_path: str) -> int:
    """A pseudo-terminal whose device side appears at link_path (as udev's by-id links do)."""
    master, slave = os.openpty()
    tty.setraw(slave)  # no echo, no newline translation: bytes as a USB-serial adapter passes them
    device = os.ttyname(slave)
    os.close(slave)
    if os.path.lexists(link_path):
        os.unlink(link_path)
    os.symlink(device, link_path)
    return master


def test_reader_over_a_pseudo_terminal_survives_a_replug(tmp_path):
    link = str(tmp_path / "trigger-board")
    master = _pty_pair(link)
    reader, pulses, statuses = _collect(link)
    reader.start()
    try:
        _next(statuses, lambda status: status.connected)
        line = format_pulse_line(7, 700)
        os.write(master, b"\xfe\xff garbage" + line[:5])
        time.sleep(0.05)
        os.write(master, line[5:])
        assert _next(pulses).counter == 7
        os.close(master)  # unplug: the device side reports an error or end of file
        _next(statuses, lambda status: not status.connected)
        master = _pty_pair(link)  # replug: a new device node behind the same stable name
        _next(statuses, lambda status: status.connected)
        time.sleep(0.1)
        os.write(master, format_pulse_line(8, 800))
        assert _next(pulses).counter == 8
    finally:
        reader.stop()
        os.close(master)


def test_reader_reports_a_port_that_does_not_exist(tmp_path):
    reader, _, statuses = _collect(str(tmp_path / "no-such-port"))
    reader.start()
    try:
        status = _next(statuses)
        assert not status.connected and "no-such-port" in status.message
    finally:
        reader.stop()
