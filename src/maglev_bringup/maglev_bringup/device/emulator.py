"""device_emulator: a maglev DAQ on a pseudo-terminal, with the plant and sensor models inside.

Hardware-in-the-loop without hardware: the emulator opens a pseudo-terminal,
links its device end to ``--link`` (give that path to ``serial_driver_node`` as
``port``), and speaks the protocol of :mod:`maglev_hardware.protocol` there on
the wall clock: after START, every control period it sends one SAMPLES frame
of the scenario's sensors and applies each COMMAND as the scenario's ``actuation`` says
(``next_tick``: the command of tick k at tick k + 1, held one period; ``on_arrival``: when it
arrives; :mod:`maglev_bringup.device.device`).  The first START begins with the start handshake: the
first :data:`HANDSHAKE_TICKS` ticks go in lockstep, each sample sent (and sent again every
:data:`HANDSHAKE_RESEND_S`) until its command arrives, then the next; the device's clock starts
with the last one's answer (the next tick one period later), as a rig waits on its pads for its
loop: the record starts at sample 0 from the scenario's initial state whatever the graph's
start-up took, and each process's first pass through its code is not on the clock.
It counts, per sample, whether the command of that sample arrived before the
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

from .device import WATCHDOG_S, EmulatedDevice

HANDSHAKE_TICKS = 10        # ticks stepped in lockstep before the clock starts (the start handshake)
HANDSHAKE_RESEND_S = 0.1    # a handshake tick's sample is sent again this often until its command arrives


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
    """The wall-clock loop of :class:`EmulatedDevice` on a file descriptor (the pty's master side)."""

    def __init__(self, device, fd, faults=None):
        self.device = device
        self.fd = fd
        self.faults = {'corrupt_every': 0, 'drop_every': 0, 'silent_after': None, 'disconnect_after': None}
        self.faults.update({k: v for k, v in (faults or {}).items() if v is not None})
        self.decoder = p.FrameDecoder()
        self.period = 1.0 / device.info.rate_hz
        self.streaming = False
        self.seq = 0
        self.log = {'late': TickSeries(boolean=True), 'latency_s': TickSeries(), 'true_gaps': TickSeries(vector=True),
                    'true_position': TickSeries(vector=True), 'magnet_gaps': TickSeries(vector=True),
                    'at_stop': TickSeries(vector=True, boolean=True), 'volts': TickSeries(vector=True),
                    'time_s': TickSeries(), 'wall_s': TickSeries()}
        self._sent_at = {}
        self._codes = None            # the A/D codes of the latest sample
        self._samples_frames = 0      # SAMPLES frames sent (the link faults count them)
        self._answered = None         # the last tick whose command came in time
        self._start = None            # time.monotonic() of the handshake's end: the device's clock runs from it
        self._started = False         # the first START has come (the handshake begins)
        self._first = None            # (payload, last sent at) of the handshake tick's sample
        self._stop = False

    def _send(self, kind, payload=b''):
        frame = bytearray(p.encode(kind, self.seq, payload))
        self.seq += 1
        if kind == p.SAMPLES:
            # Counted in frames, not ticks: a handshake tick's sample sent again is another frame (a
            # tick whose every copy were dropped would hold the handshake for ever).
            self._samples_frames += 1
            n = self._samples_frames
            if self.faults['drop_every'] and n % self.faults['drop_every'] == 0:
                return
            if self.faults['corrupt_every'] and n % self.faults['corrupt_every'] == 0:
                frame[len(frame) // 2] ^= 0x40
        if self.fd is None:
            return
        try:
            written = os.write(self.fd, bytes(frame))
        except (BlockingIOError, OSError):
            written = 0
        if written < len(frame):
            # The host does not read: like a UART FIFO the device overruns rather than stall its clock.
            self.log['overruns'] = self.log.get('overruns', 0) + 1

    def _on_frame(self, frame, now):
        if frame.kind == p.HELLO:
            self._send(p.INFO, p.info_payload(self.device.info))
        elif frame.kind == p.START:
            self.streaming = True
            self._started = True
        elif frame.kind == p.STOP:
            self.streaming = False
            self.device.switch_off()
        elif frame.kind == p.COMMAND and self.streaming:
            tick, codes = p.parse_command(frame.payload)
            if len(codes) != self.device.coils or tick not in self._sent_at:
                return
            if self._start is None:         # a handshake tick's answer (in lockstep: at once)
                self._sent_at.pop(tick)
                self._answered = tick
                self.device.command(codes, 0.0)
                self._first = None
                if tick + 1 >= HANDSHAKE_TICKS:
                    self._start = now       # the clock starts: the next tick a period on
                return
            latency = now - self._sent_at.pop(tick)
            self.log['latency_s'].append(latency)
            if tick == self.device.tick:        # in time: applied from now on
                self._answered = tick
                self.device.command(codes, latency / self.period)

    def _disconnect(self):
        """The cable is pulled: the port closes, the device runs on (its watchdog switches the coils
        off, the plant settles on its pads) until it is stopped."""
        os.close(self.fd)
        self.fd = None
        self.streaming = False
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

    def run(self, duration=None):
        """Serve until a signal or ``duration`` seconds after the first START."""
        next_tick = None
        while not self._stop:
            now = time.monotonic()
            if not self._started:
                self._read(0.05)    # before the first START nothing runs
                continue
            if self._start is None:
                self._handshake(now)
                continue
            elapsed = now - self._start
            if duration is not None and elapsed >= duration:
                break
            if self.faults['disconnect_after'] is not None and elapsed >= self.faults['disconnect_after'] \
                    and self.fd is not None:
                self._disconnect()
            if next_tick is None:
                next_tick = self._start + self.period    # tick 1 (tick 0 was the handshake's)
            if now >= next_tick:
                self._tick(now, elapsed)
                next_tick += self.period
                if next_tick < now - 10 * self.period:
                    next_tick = now     # far behind (the machine stalled): do not burst
            self._read(next_tick - time.monotonic())

    def _handshake(self, now):
        """Before the clock starts: the next handshake tick's sample out once the previous one is
        answered, then again every :data:`HANDSHAKE_RESEND_S` until its command arrives (``_on_frame``)."""
        if self._first is None:
            self._tick(now, 0.0)
            self._first = (p.samples_payload(self.device.tick, self._codes), now)
        elif self.streaming and now - self._first[1] >= HANDSHAKE_RESEND_S:
            self._send(p.SAMPLES, self._first[0])
            self._first = (self._first[0], now)
        self._read(self._first[1] + HANDSHAKE_RESEND_S - time.monotonic())

    def _tick(self, now, elapsed):
        device = self.device
        if self.log['time_s']:
            self.log['late'].append(device.tick != self._answered)
            self._sent_at.pop(device.tick - 1000, None)   # a late answer still counts its latency
            device.advance()
            if not device.plant.body.is_finite():
                # The rig itself failed (e.g. the ball stuck to the coil after commands stopped):
                # a broken device, not an emulator error.
                self.log['diverged_at_s'] = device.plant.time(device.tick)
                self._stop = True
                return
            violation = device.plant.body.physical_violation()
            if violation:
                # The model left the physical range: never a result (the run fails on it).
                self.log['unphysical'] = {'at_s': device.plant.time(device.tick), 'reason': violation}
                self._stop = True
                return
        codes = self._codes = device.sample()
        self.log['true_gaps'].append(device.truth.sensor_gaps)
        self.log['true_position'].append(device.truth.position)
        self.log['magnet_gaps'].append(device.truth.magnet_gaps)
        self.log['at_stop'].append([bool(x) for x in device.truth.at_stop])
        self.log['volts'].append(device.held)     # the coil command in force as the tick begins
        if device.tripped_at is not None and 'watchdog_at_s' not in self.log:
            self.log['watchdog_at_s'] = device.tripped_at
        self.log['time_s'].append(device.plant.time(device.tick))
        self.log['wall_s'].append(now)          # CLOCK_MONOTONIC: comparable with the runner's
        if self.streaming and (self.faults['silent_after'] is None or elapsed < self.faults['silent_after']):
            self._sent_at[device.tick] = now
            self._send(p.SAMPLES, p.samples_payload(device.tick, codes))
        device.integrate()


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
