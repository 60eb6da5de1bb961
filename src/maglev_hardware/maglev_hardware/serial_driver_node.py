"""serial_driver_node: a maglev DAQ on a serial port in place of the plant and sensor-model nodes.

A lifecycle node (rclpy.lifecycle; contract: docs/hardware.md):

* **configure** opens ``port`` (pyserial) and sends HELLO; the device's INFO
  must report the configured channels, coils and rate, else the transition
  fails with the mismatch named.
* **activate** sends START: from then on each SAMPLES frame of tick ``k`` is
  published as ``maglev_msgs/SensorSample`` (sample ``k``, stamp ``k / rate`` on
  the device's clock, also published on ``/clock`` every ``clock_period_s``), one message per topic of
  ``channel_topics``; each ``coil_command`` for the current tick goes back as a
  COMMAND frame.
* **watchdog** (armed after the first ``ARM_COMMANDS`` commands: until the graph
  answers, the device keeps its start-up state, e.g. coils off with the vehicle on its
  pads, and a graph's first messages are slow): no command for ``command_timeout_s`` (the
  message names the last tick commanded, the stale commands since and the nodes that publish
  ``coil_command``: who owes the commands), more than ``max_missed_fraction`` of the ticks of
  ``deadline_window_s`` whose command did not come before the next sample (a loop that cannot
  keep up: each such tick the device holds the previous command a period longer), a device
  that stops sending for ``device_timeout_s``, a reader of the driver's own
  that was not scheduled for as long (the process stopped or starved: named as
  the driver's stall), or a disconnect latch the
  safe state (``safe_volts`` sent every period while the device still listens),
  reported on /diagnostics at ERROR; corrupted bytes and lost frames are counted
  there (WARN).  Nothing raises out of the node.
* **deactivate** lands: a ramp from the last command to ``landing_volts`` over
  ``landing_ramp_s``, held ``landing_hold_s`` (seed 001 held its coils at a
  landing level while the pads went under the car), then coils off and STOP.
* **cleanup** and **shutdown** switch the coils off, send STOP, close the port.
"""

import math
import threading
import time
from collections import deque

import serial
from diagnostic_msgs.msg import DiagnosticStatus
from maglev_msgs.msg import CoilCommand, SensorSample
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Header

from maglev_common.messages import MessageBuilder, sample_stamp
from maglev_common.node import CLOCK_QOS, SAMPLE_QOS, StageDiagnostics, declare_parameters, run_node
from maglev_common.topics import COIL_COMMAND
from maglev_common.validation import ConfigError

from . import protocol as p
from .config import DRIVER_PARAMETERS, check_driver

READ_TIMEOUT_S = 0.01   # a read of the port returns after this long without data
build_header = MessageBuilder(Header)
build_sample, build_clock = MessageBuilder(SensorSample), MessageBuilder(ClockMsg)
STALL_READS = 5         # the reader is stalled once this many read time-outs (or the device's) pass without it
ARM_COMMANDS = 25       # the watchdogs are armed after this many commands (a graph's first are slow)


class SerialDriverNode(LifecycleNode):
    """Lifecycle driver of a DAQ speaking :mod:`maglev_hardware.protocol`."""

    def __init__(self, **node_options):
        super().__init__('serial_driver_node', **node_options)
        self.values = declare_parameters(self, DRIVER_PARAMETERS)
        self._topics = check_driver(self.values)
        self._rate = self.values['control_rate_hz']
        self._period = 1.0 / self._rate
        self._clock_every = max(1, round(self.values['clock_period_s'] * self._rate))
        # Per topic: its publisher, its channel ids and their places in a SAMPLES frame.
        self._outputs = []
        for topic in self._topics:
            places = [i for i, t in enumerate(self.values['channel_topics']) if t == topic]
            self._outputs.append((self.create_publisher(SensorSample, topic, SAMPLE_QOS),
                                  [self.values['channel_ids'][i] for i in places], places))
        self._clock_pub = self.create_publisher(ClockMsg, '/clock', CLOCK_QOS)
        # (Its name kept: a composed graph's executor serves it in-process and destroys its DDS reader.)
        self._command_topic = self.create_subscription(CoilCommand, COIL_COMMAND, self._on_command,
                                                       SAMPLE_QOS).topic_name
        self.diagnostics = StageDiagnostics(self, hardware_id=self.values['port'])
        self._lock = threading.Lock()     # the serial port's writes and the link state
        self._serial = None
        self._reader = None
        self._streaming = False           # the reader thread runs (active, and while landing)
        self._accepting = False           # coil commands are taken (active only)
        self._landing = None              # (start time, start volts) while deactivating
        self._safe_reason = None          # why the driver is in its safe state (None: it is not)
        self._disconnected = False        # the port is gone: nothing can be sent to the device
        self._seq = 0
        self._tick = None                 # latest tick received
        self._commanded_tick = None       # tick of the latest command taken
        self._stale_since = 0             # commands for older ticks since then (a publisher behind)
        self._deadlines = deque(maxlen=max(1, round(self.values['deadline_window_s'] * self._rate)))
        self._missed = 0                  # missed deadlines in self._deadlines (True: missed)
        self._last_volts = list(self.values['safe_volts'])
        self._counts = dict(samples=0, commands=0, stale_commands=0, missed_deadlines=0)
        if self.values['autostart']:
            if self.trigger_configure() == TransitionCallbackReturn.SUCCESS:
                self.trigger_activate()

    # -- lifecycle ------------------------------------------------------------------
    def on_configure(self, state):
        """Open the port and check the device's INFO against the parameters."""
        try:
            self._serial = serial.serial_for_url(self.values['port'], baudrate=self.values['baud_rate'],
                                                 timeout=READ_TIMEOUT_S, write_timeout=0.5)
            self._decoder = p.FrameDecoder()
            self._write(p.HELLO)
            info = self._await(p.INFO, self.values['configure_timeout_s'])
            if info is None:
                raise ConfigError('serial_driver_node.port', f'{self.values["port"]}: no INFO answer to HELLO '
                                                            f'within {self.values["configure_timeout_s"]:g} s')
            self.info = p.parse_info(info.payload)
            self._check(self.info)
            self.adc = p.Converter(*self.info.adc_range, self.info.adc_bits, signed=True)
            self.dac = p.Converter(*self.info.dac_range, self.info.dac_bits, signed=False)
        except (ConfigError, serial.SerialException, OSError, ValueError) as error:
            self._fail(f'configure failed: {error}')
            self._close()
            return TransitionCallbackReturn.FAILURE
        self.diagnostics.set(DiagnosticStatus.OK, 'configured', channels=self.info.channels, coils=self.info.coils)
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state):
        """Start streaming and the reader thread."""
        self._safe_reason, self._tick, self._commanded_tick, self._landing = None, None, None, None
        self._stale_since = 0
        self._deadlines.clear()
        self._missed = 0
        self._disconnected = False
        self._counts = dict(samples=0, commands=0, stale_commands=0, missed_deadlines=0)
        self._last_sample_at = self._last_command_at = time.monotonic()
        try:
            self._write(p.START)
        except (serial.SerialException, OSError) as error:
            self._fail(f'activate failed: {error}')
            return TransitionCallbackReturn.FAILURE
        self._streaming = self._accepting = True
        self._reader = threading.Thread(target=self._read_loop, name='serial_reader', daemon=True)
        self._reader.start()
        self.diagnostics.set(DiagnosticStatus.OK, 'streaming')
        self.get_logger().info(f'streaming from {self.values["port"]}')
        return super().on_activate(state)

    def on_deactivate(self, state):
        """Land: from the last command (the safe command if latched) ramp to landing_volts, hold, then
        coils off and STOP.  The reader keeps running meanwhile and sends the landing command with every
        sample, so each answers its own tick."""
        self._accepting = False
        if self._link_up():
            start = list(self.values['safe_volts'] if self._safe_reason else self._last_volts)
            self._landing = (time.monotonic(), start)
            end = time.monotonic() + self.values['landing_ramp_s'] + self.values['landing_hold_s']
            while self._link_up() and self._reader is not None and self._reader.is_alive() \
                    and time.monotonic() < end:
                time.sleep(self._period)
        self._streaming = False
        self._join_reader()
        self._landing = None
        self._switch_off()
        # The session's counts, exact, and the link's (otherwise reported only when it had errors).
        self.diagnostics.set(DiagnosticStatus.OK, 'landed, coils off', **self._counts, **vars(self._decoder.stats))
        return super().on_deactivate(state)

    def on_cleanup(self, state):
        """Coils off, STOP, close the port."""
        self._switch_off()
        self._close()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state):
        """Coils off, STOP, close the port (from any state)."""
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state):
        """A transition raised: coils off, close the port, back to unconfigured."""
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def destroy_node(self):
        """Also on SIGINT, when no shutdown transition runs: coils off, STOP, close the port."""
        self._release()
        super().destroy_node()

    def _release(self):
        """Stop streaming, coils off, STOP, close; reports nothing (the context may be shut down)."""
        self._accepting = self._streaming = False
        self._join_reader()
        self._switch_off(report=False)
        self._close()

    # -- the link -------------------------------------------------------------------
    def _check(self, info):
        expected = (len(self.values['channel_ids']), self.values['coils'])
        if info.version != p.VERSION:
            raise ConfigError('device.version', f'{info.version}, this driver speaks version {p.VERSION}')
        if (info.channels, info.coils) != expected:
            raise ConfigError('device.info', f'the device has {info.channels} channels and {info.coils} coils, '
                                             f'the parameters expect {expected[0]} and {expected[1]}')
        if abs(info.rate_hz - self._rate) > 1e-3:
            raise ConfigError('device.info', f'the device streams at {info.rate_hz:g} Hz, control_rate_hz is '
                                             f'{self._rate:g}')

    def _write(self, kind, payload=b''):
        with self._lock:
            if self._serial is None:
                raise serial.SerialException('port closed')
            self._serial.write(p.encode(kind, self._seq, payload))
            self._seq += 1

    def _await(self, kind, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for frame in self._decoder.feed(self._serial.read(256)):
                if frame.kind == kind:
                    return frame
        return None

    def _link_up(self):
        return self._serial is not None and not self._disconnected

    def _send_command(self, volts, tick, report=True):
        try:
            self._write(p.COMMAND, p.command_payload(tick, [self.dac.to_code(v) for v in volts]))
        except (serial.SerialException, OSError):
            if report:
                self._enter_safe('device disconnected', disconnected=True)

    def _switch_off(self, report=True):
        if self._link_up():
            self._send_command([0.0] * self.values['coils'], self._tick or 0, report)
            try:
                self._write(p.STOP)
            except (serial.SerialException, OSError):
                pass

    def _join_reader(self):
        if self._reader is not None and self._reader is not threading.current_thread():
            self._reader.join(timeout=1.0)
        self._reader = None

    def _close(self):
        with self._lock:
            if self._serial is not None:
                try:
                    self._serial.close()
                except (serial.SerialException, OSError):
                    pass
            self._serial = None

    # -- streaming ------------------------------------------------------------------
    def _read_loop(self):
        """Reader thread: frames to messages; the watchdogs."""
        commands_limit = self.values['command_timeout_s']
        device_limit = self.values['device_timeout_s']
        stall_limit = max(device_limit, STALL_READS * READ_TIMEOUT_S)   # above a read that waited in vain
        awake = time.monotonic()
        while self._streaming:
            try:
                data = self._serial.read(self._serial.in_waiting or 1)
            except (serial.SerialException, OSError, TypeError, AttributeError):
                self._enter_safe('device disconnected', disconnected=True)
                return
            before = vars(self._decoder.stats).copy()
            for frame in self._decoder.feed(data):
                if frame.kind == p.SAMPLES:
                    self._on_samples(frame)
            self._report_link(before)
            # An iteration of the reader that took longer than the device's time-out (the process
            # stopped or starved) is the driver's own stall, not a silent device: it says so.
            now = time.monotonic()
            stalled, awake = now - awake, now
            if self._safe_reason is None and self._landing is None and self._counts['commands'] >= ARM_COMMANDS:
                if stalled > stall_limit:
                    self._enter_safe(f'{self.get_name()} stalled: its reader was not scheduled for '
                                     f'{stalled * 1e3:.0f} ms')
                elif now - self._last_sample_at > device_limit:
                    self._enter_safe(f'device stopped answering: no sample for {device_limit * 1e3:.0f} ms')
                elif now - self._last_command_at > commands_limit:
                    self._enter_safe(f'no coil command for {commands_limit * 1e3:.0f} ms',
                                     detail=self._missing_commands)

    def _on_samples(self, frame):
        try:
            tick, codes = p.parse_samples(frame.payload)
        except ConfigError as error:
            self.diagnostics.set(DiagnosticStatus.WARN, f'bad SAMPLES frame: {error}')
            return
        if len(codes) != len(self.values['channel_ids']):
            self.diagnostics.set(DiagnosticStatus.WARN, f'SAMPLES with {len(codes)} channels dropped')
            return
        self._count_deadline(tick)
        # A tick sent again (the device's start handshake, until its command comes) is a republication:
        # the stages answer it from their caches, and a recorder keeps its first copy.
        kind = 'republished' if tick == self._tick else 'published'
        self._tick, self._last_sample_at = tick, time.monotonic()
        self._counts['samples'] += 1
        if self._counts['samples'] % 100 == 0:
            self.diagnostics.update(**self._counts)
        stamp = sample_stamp(tick, self._rate)
        if self.values['publish_clock'] and tick % self._clock_every == 0:
            self._clock_pub.publish(build_clock(clock=stamp))
            self.diagnostics.count(self._clock_pub, kind)
        volts = [self.adc.to_volts(c) for c in codes]
        header = build_header(stamp=stamp, frame_id=self.values['frame_id'])
        for publisher, channel_ids, places in self._outputs:
            msg = build_sample(header=header, sample=tick, channel_ids=channel_ids, volts=[volts[i] for i in places])
            publisher.publish(msg)
            self.diagnostics.count(publisher, kind)
        if self._landing is not None:
            begin, start = self._landing
            ramp = self.values['landing_ramp_s']
            x = min(1.0, (time.monotonic() - begin) / ramp) if ramp > 0 else 1.0
            self._send_command([a + (b - a) * x for a, b in zip(start, self.values['landing_volts'])], tick)
        elif self._safe_reason is not None:
            self._send_command(self.values['safe_volts'], tick)

    def _count_deadline(self, tick):
        """Before tick ``tick`` is taken: did the previous tick's command come in time?  Counted once the
        watchdogs are armed; more than ``max_missed_fraction`` of a full window latches the safe state."""
        previous = self._tick
        if previous is None or tick != previous + 1 or self._safe_reason is not None or self._landing is not None \
                or self._counts['commands'] < ARM_COMMANDS:
            return
        missed = self._commanded_tick != previous
        window = self._deadlines
        if len(window) == window.maxlen:
            self._missed -= window[0]
        window.append(missed)
        self._missed += missed
        self._counts['missed_deadlines'] += missed
        limit = self.values['max_missed_fraction']
        if len(window) == window.maxlen and self._missed > limit * len(window):
            self._enter_safe(f'the loop missed {self._missed} of its last {len(window)} deadlines '
                             f'({self._missed / len(window):.0%}, at most {limit:.0%}: no command for the tick '
                             f'before the next sample)', detail=self._missing_commands)

    def _on_command(self, msg):
        tick = self._tick
        if not self._accepting or tick is None:
            return
        if msg.sample != tick:
            self._counts['stale_commands'] += 1
            self._stale_since += 1
            return
        self._last_command_at, self._commanded_tick, self._stale_since = time.monotonic(), tick, 0
        if self._safe_reason is not None:
            return      # latched: the safe command goes with every sample until deactivate
        volts = list(msg.volts)
        if len(volts) != self.values['coils'] or not all(map(math.isfinite, volts)):
            self._enter_safe(f'coil_command for sample {msg.sample} must be {self.values["coils"]} finite volts, '
                             f'got {volts}')
            return
        self._last_volts = volts if not msg.safe_state else list(self.values['safe_volts'])
        self._counts['commands'] += 1
        self._send_command(self._last_volts, tick)

    def _missing_commands(self):
        """Which commands are missing and who owes them: the last tick commanded against the device's, the
        commands for older ticks since (a publisher behind, not silent) and the nodes publishing
        ``coil_command`` (none: its publisher is gone)."""
        publishers = sorted({info.node_name for info in self.get_publishers_info_by_topic(self._command_topic)})
        owed = f'published by {", ".join(publishers)}' if publishers else f'{self._command_topic} has no publisher'
        return (f'the last for tick {self._commanded_tick}, the device at tick {self._tick}, '
                f'{self._stale_since} stale since; {owed}')

    def _enter_safe(self, reason, disconnected=False, detail=None):
        """Latch the safe state (the first reason stays) and send the safe volts unless the port is gone;
        then report it, with ``detail()`` in parentheses if given (what is looked up after the safe command)."""
        self._disconnected = self._disconnected or disconnected
        if self._safe_reason is not None:
            return
        self._safe_reason = reason
        if not self._disconnected:
            self._send_command(self.values['safe_volts'], self._tick or 0)
        if detail is not None:
            try:
                self._safe_reason = reason = f'{reason} ({detail()})'
            except Exception as error:  # noqa: BLE001 - a graph query failing must not keep the reason back
                self._safe_reason = reason = f'{reason} (no detail: {error})'
        self.get_logger().error(f'safe state: {reason}')
        self.diagnostics.set(DiagnosticStatus.ERROR, f'safe state: {reason}', safe_state='true',
                             last_sample=self._tick if self._tick is not None else -1, **self._counts)

    def _report_link(self, before):
        stats = vars(self._decoder.stats)
        if any(stats[k] != before[k] for k in ('crc_errors', 'lost_frames', 'skipped_bytes')):
            level = DiagnosticStatus.ERROR if self._safe_reason else DiagnosticStatus.WARN
            self.diagnostics.set(level, self._safe_reason or 'link errors (corrupted or lost frames)',
                                 **{k: stats[k] for k in ('frames', 'crc_errors', 'lost_frames', 'skipped_bytes')})

    def _fail(self, message):
        self.get_logger().error(message)
        self.diagnostics.set(DiagnosticStatus.ERROR, message)


def main(args=None):
    """Console script ``serial_driver_node``."""
    return run_node(SerialDriverNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
