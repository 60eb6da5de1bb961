"""device_emulator: a maglev DAQ on a pseudo-terminal, the firmware's core inside with the plant and sensor models.

Hardware-in-the-loop without hardware: the emulator opens a pseudo-terminal,
links its device end to ``--link`` (give that path to ``serial_driver_node`` as
``port``), and runs the DAQ firmware's own logic there on the wall clock (``firmware/core``
through :mod:`maglev_bringup.device.firmware`; :mod:`maglev_bringup.device.device` puts the
scenario's plant and sensors behind it): its decoder takes the bytes, its device answers HELLO,
START and STOP, steps the start handshake (the first ticks in lockstep, each sample sent again
until its command arrives: the record starts at sample 0 from the scenario's initial state
whatever the graph's start-up took), sends one SAMPLES frame every control period once its clock
runs, applies each COMMAND as the scenario's ``actuation`` says and runs the watchdog.  The
emulator is the hardware layer around it: the tick timer, the link and its faults, and the log.
It records, per sample, whether the command of that sample arrived before the
next sample was due (``late`` otherwise, a missed deadline: the device holds the previous one),
and the latency of every command from its SAMPLES frame (late ones included), and writes them
with the plant's true state (``true_gaps`` at the sensors, ``true_position`` of every coordinate,
``magnet_gaps`` and ``at_stop`` of every magnet) and the coil command in force at every tick
(``volts``) to ``--out`` (JSON) when it stops (SIGINT/SIGTERM, ``--duration``,
the plant's state overflowing: ``diverged_at_s``, or leaving the physical range: ``unphysical``;
``watchdog_at_s``: when the device's watchdog switched the coils off).  Like a DAQ on a rig, its clock and its
plant run from the first START on: STOP switches the coils off and stops the stream, and the
plant goes on under 0 V (the vehicle settles on its pads) until the next START (a driver's
deactivate then activate); the ticks between are logged as late (no command was due).

Faults for tests: ``--corrupt-every N`` flips a byte in every Nth SAMPLES
frame, ``--drop-every N`` does not send every Nth, ``--silent-after S`` stops
sending after S seconds of streaming (the port stays open), ``--disconnect-after S``
closes the port (the device runs on behind it: its watchdog switches the coils off).

    device_emulator --scenario config/scenarios/costa_sensor_offset.yaml --link /tmp/maglev_daq
"""

import argparse
import gc
import json
import os
import select
import signal
import sys
import time
import tty
from array import array

from maglev_bringup.compile.scenario import compile_scenario
from maglev_common.validation import ConfigError
from maglev_hardware import protocol as p

from . import firmware
from .device import WATCHDOG_S, EmulatedDevice


class TickSeries:
    """One per-tick series of the log, a value or a vector a tick, in one flat array.

    A list a tick would give the garbage collector a container to traverse per tick and series: a
    full collection takes ~0.1 s per million such lists on the BENCHMARKS.md machine, which after a
    few minutes at 250 Hz stalled the device past the driver's 30 ms watchdog ("device stopped
    answering").  An ``array`` of numbers is not tracked at all.

    Parameters
    ----------
    vector : bool
        A tick's value is a sequence (its length is the first one's).
    boolean : bool
        The values are True/False (stored as bytes).
    """

    def __init__(self, vector=False, boolean=False):
        self._values = array('b' if boolean else 'd')
        self._vector, self._boolean = vector, boolean
        self._width = None

    def append(self, value):
        """Add one tick's value (a number, or a sequence of the series' width)."""
        if not self._vector:
            self._values.append(value)
            return
        if self._width is None:
            self._width = len(value)
        self._values.extend(value)

    def __len__(self):
        return len(self._values) // (self._width or 1) if self._vector else len(self._values)

    def tolist(self):
        """The series as JSON takes it: a list a tick (of lists for vectors; bools for a boolean series)."""
        flat = [bool(v) for v in self._values] if self._boolean else self._values.tolist()
        if not self._vector:
            return flat
        width = self._width or 1
        return [flat[i:i + width] for i in range(0, len(flat), width)]


def log_record(log):
    """The emulator's ``log`` with every :class:`TickSeries` as a list (``device.json``'s content)."""
    return {key: value.tolist() if isinstance(value, TickSeries) else value for key, value in log.items()}


class Emulator:
    """The wall-clock loop of :class:`EmulatedDevice` on a file descriptor (the pty's master side): the
    hardware layer's timer, its link (with the faults), and the log of what happened at every tick."""

    def __init__(self, device, fd, faults=None):
        self.device = device
        self.fd = fd
        self.faults = {'corrupt_every': 0, 'drop_every': 0, 'silent_after': None, 'disconnect_after': None}
        self.faults.update({k: v for k, v in (faults or {}).items() if v is not None})
        self.decoder = firmware.FrameDecoder()
        self.period = 1.0 / device.info.rate_hz
        self.log = {'late': TickSeries(boolean=True), 'latency_s': TickSeries(), 'true_gaps': TickSeries(vector=True),
                    'true_position': TickSeries(vector=True), 'magnet_gaps': TickSeries(vector=True),
                    'at_stop': TickSeries(vector=True, boolean=True), 'volts': TickSeries(vector=True),
                    'time_s': TickSeries(), 'wall_s': TickSeries()}
        self._sent_at = {}            # tick -> time.monotonic() its SAMPLES went out (a command's latency from it)
        self._samples_frames = 0      # SAMPLES frames sent (the link faults count them)
        self._start = None            # time.monotonic() of the handshake's end: the device's clock runs from it
        self._next_period = None      # when the tick timer's next period ends
        self._stop = False

    def _elapsed(self, now):
        return 0.0 if self._start is None else now - self._start

    def _transmit(self, now):
        """Put the device's outbox on the link, with the link's faults."""
        for frame in self.device.outbox:
            frame = bytearray(frame)
            if frame[2] == p.SAMPLES:
                silent = self.faults['silent_after']
                if silent is not None and self._elapsed(now) >= silent:
                    continue
                # Counted in frames, not ticks: a handshake tick's sample sent again is another frame (a
                # tick whose every copy were dropped would hold the handshake for ever).
                self._samples_frames += 1
                n = self._samples_frames
                if self.faults['drop_every'] and n % self.faults['drop_every'] == 0:
                    continue
                if self.faults['corrupt_every'] and n % self.faults['corrupt_every'] == 0:
                    frame[len(frame) // 2] ^= 0x40
            if self.fd is None:
                continue
            try:
                written = os.write(self.fd, bytes(frame))
            except (BlockingIOError, OSError):
                written = 0
            if written < len(frame):
                # The host does not read: like a UART FIFO the device overruns rather than stall its clock.
                self.log['overruns'] = self.log.get('overruns', 0) + 1

    def _after(self, flags, now):
        """Log and send what a call to the device did."""
        device = self.device
        if device.failure:
            at_s = device.plant.time(device.tick)
            if 'diverged' in device.failure:
                self.log['diverged_at_s'] = at_s
            else:
                self.log['unphysical'] = {'at_s': at_s, 'reason': device.failure['unphysical']}
            self._stop = True
            return
        if flags & firmware.CLOCK_START:
            self._start = now               # the clock starts: the next tick a period on
            self._next_period = now + self.period
        if flags & firmware.TICK:
            self._log_tick(now)
        self._transmit(now)

    def _log_tick(self, now):
        device, log = self.device, self.log
        if log['time_s']:
            log['late'].append(device.core.last_missed)
            self._sent_at.pop(device.tick - 1000, None)   # a late answer still counts its latency
        log['true_gaps'].append(device.truth.sensor_gaps)
        log['true_position'].append(device.truth.position)
        log['magnet_gaps'].append(device.truth.magnet_gaps)
        log['at_stop'].append([bool(x) for x in device.truth.at_stop])
        log['volts'].append(device.held)     # the coil command in force as the tick begins
        if device.tripped_at is not None and 'watchdog_at_s' not in log:
            log['watchdog_at_s'] = device.tripped_at
        log['time_s'].append(device.plant.time(device.tick))
        log['wall_s'].append(now)          # CLOCK_MONOTONIC: comparable with the runner's
        if device.core.streaming and self.fd is not None:
            self._sent_at[device.tick] = now

    def _on_frame(self, frame, now):
        device = self.device
        sent = self._sent_at.get(device.tick)
        fraction = (now - sent) / self.period if self._start is not None and sent is not None else 0.0
        flags = device.on_frame(frame, fraction)
        if flags & (firmware.APPLIED | firmware.LATE):
            sent = self._sent_at.pop(device.core.last_command_tick, None)
            if sent is not None and self._start is not None:
                self.log['latency_s'].append(now - sent)
        self._after(flags, now)

    def _disconnect(self):
        """The cable is pulled: the port closes, the device runs on (its watchdog switches the coils
        off, the plant settles on its pads) until it is stopped."""
        os.close(self.fd)
        self.fd = None
        self.log['disconnected_at_s'] = self.device.plant.time(self.device.tick)

    def _read(self, timeout):
        if self.fd is None:
            time.sleep(max(timeout, 0.0))
            return
        ready, _, _ = select.select([self.fd], [], [], max(timeout, 0.0))
        if not ready:
            return
        try:
            data = os.read(self.fd, 4096)
        except OSError:
            time.sleep(0.01)    # no driver on the other end yet (or it closed): nothing to read
            return
        now = time.monotonic()
        for frame in self.decoder.feed(data):
            self._on_frame(frame, now)
            if self._stop:
                return

    def run(self, duration=None):
        """Serve until a signal or ``duration`` seconds after the device's clock started."""
        while not self._stop:
            now = time.monotonic()
            if self.device.core.mode == firmware.IDLE:
                self._read(0.05)    # before the first START nothing runs
                continue
            if self._start is not None:
                elapsed = now - self._start
                if duration is not None and elapsed >= duration:
                    break
                if self.faults['disconnect_after'] is not None and elapsed >= self.faults['disconnect_after'] \
                        and self.fd is not None:
                    self._disconnect()
            if self._next_period is None:
                self._next_period = now + self.period   # the timer runs from the first START
            if now >= self._next_period:
                self._next_period += self.period
                if self._next_period < now - 10 * self.period:
                    self._next_period = now     # far behind (the machine stalled): do not burst
                self._after(self.device.on_period(), now)
                continue
            self._read(self._next_period - time.monotonic())


def main(argv=None):
    """Console script ``device_emulator``."""
    parser = argparse.ArgumentParser(prog='device_emulator', description=__doc__.split('\n\n')[0])
    parser.add_argument('--scenario', required=True, help='scenario whose rig (plant, sensors) the device carries')
    parser.add_argument('--link', required=True, help='path to create as a link to the device end of the pty')
    parser.add_argument('--out', help='JSON file for the per-sample timing and the true gaps')
    parser.add_argument('--duration', type=float, help='stop this many seconds after the first START')
    parser.add_argument('--watchdog-s', type=float, default=WATCHDOG_S,
                        help=f'time without a command before the coils go off, s (default {WATCHDOG_S:g})')
    for name in ('corrupt-every', 'drop-every'):
        parser.add_argument(f'--{name}', type=int, default=0)
    for name in ('silent-after', 'disconnect-after'):
        parser.add_argument(f'--{name}', type=float)
    args = parser.parse_args(argv)
    try:
        device = EmulatedDevice(compile_scenario(args.scenario), args.watchdog_s)
    except ConfigError as error:
        print(f'device_emulator: invalid scenario {args.scenario}: {error}', file=sys.stderr)
        return 2
    master, slave = os.openpty()
    tty.setraw(slave)
    os.set_blocking(master, False)
    if os.path.lexists(args.link):
        os.unlink(args.link)
    emulator = Emulator(device, master, {k: getattr(args, k) for k in
                                         ('corrupt_every', 'drop_every', 'silent_after', 'disconnect_after')})
    os.symlink(os.ttyname(slave), args.link)

    def stop(signum, frame):
        emulator._stop = True
    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    print(f'device_emulator: {device.info.channels} channels, {device.coils} coils at '
          f'{device.info.rate_hz:g} Hz on {args.link} -> {os.ttyname(slave)}', flush=True)
    # As the node processes do (maglev_common.node.freeze_startup_heap): the collector's full passes then
    # traverse nothing of the start-up heap, whose stalls would be the device's.
    gc.collect()
    gc.freeze()
    try:
        emulator.run(args.duration)
    finally:
        if emulator.fd is not None:
            os.close(master)
        os.close(slave)
        os.unlink(args.link)
        if args.out:   # whole or not at all: a writer killed half-way leaves no truncated log
            partial = args.out + '.partial'
            with open(partial, 'w', encoding='utf-8') as stream:
                json.dump(dict(log_record(emulator.log), link=vars(emulator.decoder.stats)), stream)
            os.replace(partial, args.out)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
