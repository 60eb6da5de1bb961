"""The DAQ firmware's STM32F405 image (firmware/stm32f4) booted in QEMU (``-M netduinoplus2``): its
USART1 is a pseudo-terminal, TIM4's compare registers (the coils' PWM) are read through QMP.

With the protocol directly (pyserial and maglev_hardware.protocol): HELLO is answered with the board's
INFO (firmware/stm32f4/board.h); START runs the start handshake, then samples stream at the rate on
QEMU's clock; the commands reach TIM4's CCR1..4; a damaged COMMAND or one of the wrong coil count is
not acted on; without commands the firmware's watchdog switches the outputs off and keeps them off,
commands or not, until STOP and START.  Then serial_driver_node in process on the pty, answered by a
small allocation node: it configures (INFO matches), streams, the outputs follow its commands, and go
to its safe level when the answers stop (its safe state, on an image whose watchdog is longer than
the driver's: see below and the test).

Three images: the default one (``make -C firmware stm32``, 1 kHz) for INFO, the start handshake and
SysTick's period; one built at 100 Hz (build/stm32f4-100hz: board.h's timing otherwise) for the
samples' rate in host time and the watchdog's test; and one at 100 Hz with a 1 s watchdog
(``WATCHDOG_MS=1000``, build/stm32f4-100hz-watchdog1000ms) for the tests whose subject is not the
watchdog's timing (the commands reaching the PWM, the damaged and wrong-length ones,
serial_driver_node).  QEMU 7.2's USART model hands the guest one received byte at a time, ~64 us each
on this machine (15 kB/s), so a 20-byte COMMAND takes ~1.3 ms to arrive, longer than a 1 kHz period: at
1 kHz every command would be late (the samples go out at the full rate; the receive path is QEMU's
limit, not the board's: at 2 Mbit/s a COMMAND takes 0.1 ms on the wire).  The tests that answer every sample
run a 100 Hz image (10 ms a period for the host's answers and serial_driver_node's round trip through
DDS, all in this one Python process).  On a machine with every core busy the host's answers come late
enough to trip a 30 ms watchdog (3 ticks), so the commands' test and serial_driver_node's run an image
with a 1 s watchdog (make WATCHDOG_MS); the watchdog's own test keeps board.h's 30 ms.  With every core
busy QEMU also loses SysTick interrupts at 1 kHz (the firmware's own tick count falls behind: about
810-830 ticks a second of 1000; 100 of 100 at 100 Hz): the rate in host time is measured on the 100 Hz
image, and the default image's period is read from SysTick's reload register.

Needs arm-none-eabi-gcc and qemu-system-arm (``./setup.sh --firmware``); skipped without them.
"""

import json
import os
import re
import shutil
import socket
import subprocess
import tempfile
import threading
import time

import pytest

from maglev_hardware import protocol as p

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIRMWARE = os.path.join(REPO, 'firmware')
LOOP_RATE_HZ = 100               # the image of the tests that answer the samples (the module's docstring)
RELAXED_WATCHDOG_MS = 1000       # the watchdog of the image of the tests whose subject is not the watchdog
RELAXED = f'{LOOP_RATE_HZ}hz-watchdog{RELAXED_WATCHDOG_MS}ms'      # that image's key in images()
SYST_RVR = 0xE000E014            # SysTick's reload value: one tick is RVR + 1 cycles of SYSCLK
TIM4_CCR1 = 0x40000834           # TIM4's CCR1..CCR4: the D/A codes of coils 1..4
RATE_TOLERANCE = 0.15            # samples counted over host time against the rate
# QEMU's timers run on the host's clock and its vCPU needs ~20 % of a core at 1 kHz: with every core
# busy elsewhere its periods stretch (two busy loops on this 2-core machine: ~450 samples/s of 1000).
STARVED = "(QEMU's timers and vCPU run on the host: is every core busy?)"
WATCHDOG_MARGIN_S = 0.08          # host-side slack on the firmware's watchdog time (RX of a command, QMP polls)

pytestmark = [pytest.mark.firmware, pytest.mark.realtime]


def _board_constants():
    """The ``#define`` integers of firmware/stm32f4/board.h (MLV_RATE_HZ, MLV_WATCHDOG_MS: the defaults)."""
    with open(os.path.join(FIRMWARE, 'stm32f4', 'board.h'), encoding='utf-8') as stream:
        text = stream.read()
    return {name: int(value) for name, value in
            re.findall(r'^#define\s+(BOARD_\w+|MLV_RATE_HZ|MLV_WATCHDOG_MS)\s+\(?(-?\d+)u?\)?\s*(?:/\*.*)?$',
                       text, re.M)}


BOARD = _board_constants()


def _watchdog_ticks(rate):
    """The firmware's watchdog in ticks, as the emulator and board.h round it."""
    return max(1, round(BOARD['MLV_WATCHDOG_MS'] / 1000.0 * rate))


def toolchain_missing():
    """'' if the cross compiler and QEMU are on PATH, else the skip's reason naming them."""
    missing = [tool for tool in ('arm-none-eabi-gcc', 'qemu-system-arm') if shutil.which(tool) is None]
    return f'{" and ".join(missing)} not on PATH: ./setup.sh --firmware installs the firmware toolchain' \
        if missing else ''


@pytest.fixture(scope='module')
def images():
    """The default image, the LOOP_RATE_HZ one and the LOOP_RATE_HZ one with the RELAXED_WATCHDOG_MS
    watchdog beside it (make's STM32_BUILD), built by make: {rate or RELAXED: path of the ELF}."""
    missing = toolchain_missing()
    if missing:
        pytest.skip(missing)
    built = {}
    for key, directory, extra in (
            (BOARD['MLV_RATE_HZ'], 'stm32f4', []),
            (LOOP_RATE_HZ, f'stm32f4-{LOOP_RATE_HZ}hz', [f'RATE_HZ={LOOP_RATE_HZ}']),
            (RELAXED, f'stm32f4-{RELAXED}', [f'RATE_HZ={LOOP_RATE_HZ}', f'WATCHDOG_MS={RELAXED_WATCHDOG_MS}'])):
        if directory != 'stm32f4':
            extra = [*extra, f'STM32_BUILD=build/{directory}']
        run = subprocess.run(['make', '-C', FIRMWARE, 'stm32', *extra], capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stdout + run.stderr
        built[key] = os.path.join(FIRMWARE, 'build', directory, 'maglev_daq.elf')
    return built


class Board:
    """QEMU running an image, its monitor on QMP, its USART1 on a pty (opened here unless
    ``open_port`` is false: then the pty's path is :attr:`pty` for someone else to open)."""

    def __init__(self, elf, open_port=True):
        self._dir = tempfile.mkdtemp(prefix='mlv-qemu-')     # short: a unix socket's path has 108 bytes
        path = os.path.join(self._dir, 'qmp.sock')
        # -S: the CPU waits for QMP's cont, so that nothing the firmware sends comes before the pty is
        # open (QEMU drops what it writes to an unopened pty).
        self.process = subprocess.Popen(
            ['qemu-system-arm', '-M', 'netduinoplus2', '-kernel', elf, '-nographic', '-serial', 'pty',
             '-monitor', 'none', '-qmp', f'unix:{path},server=on,wait=off', '-S'],
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        self.port = None
        self._lock = threading.Lock()
        try:
            deadline = time.monotonic() + 10.0
            while True:
                try:
                    self._qmp = socket.socket(socket.AF_UNIX)
                    self._qmp.settimeout(5.0)
                    self._qmp.connect(path)
                    break
                except OSError:
                    self._qmp.close()
                    assert self.process.poll() is None and time.monotonic() < deadline, self._output()
                    time.sleep(0.02)
            self._stream = self._qmp.makefile('rw')
            self._stream.readline()                                # the greeting
            self.command('qmp_capabilities')
            chardevs = self.command('query-chardev')
            self.pty = next(c['filename'] for c in chardevs if c['label'] == 'serial0').removeprefix('pty:')
            if open_port:
                import serial
                self.port = serial.Serial(self.pty, timeout=0.01)
            self.command('cont')
        except BaseException:
            self.close()
            raise

    def command(self, name, **arguments):
        """A QMP command's return value (events in between are skipped)."""
        with self._lock:
            self._stream.write(json.dumps({'execute': name, 'arguments': arguments}) + '\n')
            self._stream.flush()
            while True:
                answer = json.loads(self._stream.readline())
                if 'error' in answer:
                    raise RuntimeError(f'QMP {name}: {answer["error"]}')
                if 'return' in answer:
                    return answer['return']

    def outputs(self):
        """TIM4's CCR1..CCR4 (the coils' D/A codes) as the guest last wrote them."""
        text = self.command('human-monitor-command', **{'command-line': f'xp /4wx {TIM4_CCR1:#x}'})
        return [int(word, 16) for word in text.split(':', 1)[1].split()]

    def _output(self):
        return self.process.stdout.read().decode(errors='replace') if self.process.poll() is not None else ''

    def close(self):
        if self.port is not None:
            self.port.close()
        self.process.kill()
        self.process.wait(timeout=10)
        self.process.stdout.close()
        shutil.rmtree(self._dir, ignore_errors=True)


@pytest.fixture
def boot(images):
    """boot(image, open_port=True): a :class:`Board` running that image (a rate or RELAXED: images()),
    killed afterwards."""
    boards = []

    def start(image, open_port=True):
        boards.append(Board(images[image], open_port))
        return boards[-1]
    try:
        yield start
    finally:
        for board in boards:
            board.close()


class Host:
    """The host's end of the link, a reader thread of its own: every SAMPLES frame is kept as
    (host time, tick, codes) and answered with the frames ``reply(tick, host)`` returns (bytes, or
    None for no answer); INFO frames are kept."""

    def __init__(self, port):
        self.port = port
        self.decoder = p.FrameDecoder()
        self.samples, self.infos = [], []
        self.reply = None
        self.commands_sent = 0
        self.last_command_at = None
        self._seq = 0
        self._lock = threading.Lock()
        self._write_lock = threading.Lock()     # the reader's answers and the test's frames: whole
        self._running = True
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def frame(self, kind, payload=b''):
        """The bytes of our next frame (its seq taken)."""
        with self._lock:
            data = p.encode(kind, self._seq, payload)
            self._seq += 1
        return data

    def command(self, tick, codes):
        return self.frame(p.COMMAND, p.command_payload(tick, codes))

    def send(self, data):
        with self._write_lock:
            self.port.write(data)

    def answer_with(self, codes):
        """Answer every sample with a COMMAND of these codes."""
        self.reply = lambda tick, host: host.command(tick, codes)

    def _read(self):
        while self._running:
            data = self.port.read(self.port.in_waiting or 1)
            now = time.monotonic()
            for frame in self.decoder.feed(data):
                if frame.kind == p.INFO:
                    self.infos.append(p.parse_info(frame.payload))
                elif frame.kind == p.SAMPLES:
                    tick, codes = p.parse_samples(frame.payload)
                    self.samples.append((now, tick, codes))
                    reply = self.reply
                    answer = reply(tick, self) if reply is not None else None
                    if answer:
                        self.send(answer)
                        self.commands_sent += 1
                        self.last_command_at = time.monotonic()

    def hello(self, timeout_s=5.0):
        """HELLO until INFO comes (QEMU notices an opened pty within its 1 s poll): the INFO."""
        deadline = time.monotonic() + timeout_s
        while not self.infos and time.monotonic() < deadline:
            self.send(self.frame(p.HELLO))
            wait_for(lambda: self.infos, 0.25)
        assert self.infos, f'no INFO answered HELLO within {timeout_s:g} s'
        return self.infos[0]

    def ticks(self):
        return [tick for _, tick, _ in self.samples]

    def stop(self):
        self._running = False
        self._thread.join(timeout=2.0)


def wait_for(condition, timeout_s, poll_s=0.005):
    deadline = time.monotonic() + timeout_s
    while not condition() and time.monotonic() < deadline:
        time.sleep(poll_s)
    return condition()


@pytest.fixture
def host(boot):
    """host(image): a :class:`Host` on a booted board of that image (boot), past HELLO: (host, board, info)."""
    hosts = []

    def start(image):
        board = boot(image)
        hosts.append(Host(board.port))
        return hosts[-1], board, hosts[-1].hello()
    try:
        yield start
    finally:
        for h in hosts:
            h.stop()


def _handshake(host, codes, start=True):
    """START (unless sent already), then answer every sample with ``codes``: returns once the ten
    handshake ticks are answered."""
    host.answer_with(codes)
    if start:
        host.send(host.frame(p.START))
    handshake = BOARD['BOARD_HANDSHAKE_TICKS']
    assert wait_for(lambda: any(tick >= handshake for tick in host.ticks()), 5.0), host.ticks()


def test_hello_is_answered_with_the_boards_info(host):
    """INFO says what board.h says: 8 channels, 4 coils, 12-bit converters and their ranges, the rate."""
    _, _, info = host(BOARD['MLV_RATE_HZ'])
    assert info == p.DeviceInfo(version=p.VERSION, channels=BOARD['BOARD_CHANNELS'], coils=BOARD['BOARD_COILS'],
                                adc_bits=BOARD['BOARD_ADC_BITS'], dac_bits=BOARD['BOARD_DAC_BITS'],
                                rate_hz=float(BOARD['MLV_RATE_HZ']),
                                adc_range=(BOARD['BOARD_ADC_LOW_MV'] / 1e3, BOARD['BOARD_ADC_HIGH_MV'] / 1e3),
                                dac_range=(BOARD['BOARD_DAC_LOW_MV'] / 1e3, BOARD['BOARD_DAC_HIGH_MV'] / 1e3))
    assert (info.channels, info.coils, info.rate_hz, info.adc_bits, info.dac_bits) == (8, 4, 1000.0, 12, 12)


def _stream_unanswered(host, seconds):
    """After the handshake: no answers for that long (the watchdog trips; the samples stream on).  Every
    tick once, none lost; the samples received in that time as (host time, tick, codes)."""
    host.reply = None
    start = time.monotonic()
    time.sleep(seconds)
    everything = host.ticks()
    handshake = [tick for tick in everything if tick < BOARD['BOARD_HANDSHAKE_TICKS']]
    assert sorted(set(handshake)) == list(range(BOARD['BOARD_HANDSHAKE_TICKS']))
    streamed = everything[len(handshake):]
    assert streamed == list(range(streamed[0], streamed[0] + len(streamed))), 'a tick lost or repeated'
    assert host.decoder.stats.crc_errors == host.decoder.stats.lost_frames == 0
    return [s for s in host.samples if start <= s[0] < start + seconds]


@pytest.mark.timing
def test_the_start_handshake_then_samples_at_the_rate_on_qemus_clock(host):
    """The default (1 kHz) image: after START, SAMPLES 0 again every 0.1 s until its COMMAND comes,
    then ticks 1..9 one per answer, then the clock runs: every tick once, none lost, and SysTick's
    period is the rate's (its reload value + 1 = 168 MHz / rate cycles: exact, whatever the load; the
    rate in host time is the next test's, on the 100 Hz image, the module's docstring).  The A/D codes
    are the counts - 2048 of IN0..IN7 in order: QEMU's ADC (which the firmware cannot steer) returns 7
    more at each read, from 7."""
    host, board, info = host(BOARD['MLV_RATE_HZ'])
    host.send(host.frame(p.START))
    assert wait_for(lambda: len(host.samples) >= 3, 2.0), host.samples
    first = host.samples[:3]
    assert [tick for _, tick, _ in first] == [0, 0, 0]                    # unanswered: sent again
    gaps = [b[0] - a[0] for a, b in zip(first, first[1:])]
    assert all(0.05 < gap < 0.3 for gap in gaps), gaps                    # every 0.1 s of QEMU's clock
    assert list(first[0][2]) == [7 * (i + 1) - 2048 for i in range(8)]    # -2041, -2034, ...
    _handshake(host, [0, 0, 0, 0], start=False)
    streamed = _stream_unanswered(host, 1.0)
    assert len(streamed) > 0.5 * info.rate_hz, f'{len(streamed)} samples in 1 s {STARVED}'
    text = board.command('human-monitor-command', **{'command-line': f'x /1wx {SYST_RVR:#x}'})
    reload = int(text.split(':', 1)[1].split()[0], 16)
    assert (reload + 1) * info.rate_hz == BOARD['BOARD_SYSCLK_HZ'], reload


@pytest.mark.timing
def test_the_samples_come_at_the_rate_in_host_time(host):
    """The 100 Hz image (the rate QEMU keeps on a busy machine: the module's docstring), after the
    handshake and unanswered: over 2 s of host time the samples come at INFO's rate (within 15 %),
    every tick once, none lost."""
    host, _, info = host(LOOP_RATE_HZ)
    assert info.rate_hz == LOOP_RATE_HZ
    _handshake(host, [0, 0, 0, 0])
    rate = len(_stream_unanswered(host, 2.0)) / 2.0
    assert abs(rate - info.rate_hz) <= RATE_TOLERANCE * info.rate_hz, f'{rate:g} samples/s {STARVED}'


A = [1000, 2000, 3000, 4000]
B = [4095, 1, 2048, 123]
C = [111, 222, 333, 444]


def _outputs_become(board, codes, timeout_s=2.0):
    return wait_for(lambda: board.outputs() == codes, timeout_s, poll_s=0.01)


def _outputs_over(board, seconds):
    """TIM4's CCRs read repeatedly for that long."""
    seen, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        seen.append(board.outputs())
        time.sleep(0.01)
    return seen


def test_commands_reach_the_pwm_and_damaged_or_wrong_length_ones_do_not(host):
    """Answered samples' codes appear in TIM4's CCR1..4 (a new one too); a COMMAND with a damaged CRC sent
    before the valid one of each tick is never acted on, nor one of 3 or 5 coils: the outputs stay the
    valid codes (had the device taken any of them, it would have refused the valid one as the tick's
    second).  On the image with the 1 s watchdog (RELAXED: the subject is not the watchdog's timing;
    with board.h's 30 ms a busy machine's late answers tripped it and every CCR read 0)."""
    host, board, _ = host(RELAXED)
    _handshake(host, A)
    assert _outputs_become(board, A), board.outputs()
    host.answer_with(B)
    assert _outputs_become(board, B), board.outputs()

    def damaged(tick, h):
        bad = bytearray(h.command(tick, C))
        bad[-1] ^= 0xFF                                      # the CRC
        return bytes(bad) + h.command(tick, B)
    before = host.decoder.stats.frames
    host.reply = damaged
    seen = _outputs_over(board, 0.5)
    assert seen and all(o == B for o in seen), [o for o in seen if o != B][:3]

    def wrong_length(tick, h):
        return h.command(tick, C[:3] if tick % 2 else C + [555]) + h.command(tick, B)   # 3 or 5 coils
    host.reply = wrong_length
    seen = _outputs_over(board, 0.5)
    assert seen and all(o == B for o in seen), [o for o in seen if o != B][:3]
    assert host.decoder.stats.frames - before > 0.5 * LOOP_RATE_HZ    # streaming went on meanwhile
    host.answer_with(A)
    assert _outputs_become(board, A), board.outputs()         # and valid commands still are taken


@pytest.mark.timing
def test_the_watchdog_switches_the_outputs_off_and_keeps_them_off_until_stop_and_start(host):
    """Commands stop: after the watchdog time (30 ms: 3 ticks at 100 Hz, less two ticks) and within it
    plus 80 ms the CCRs are 0 (measured: ~41 ms after the last command was sent: the tick it answered
    ends first, and QEMU takes ~1.3 ms to pass a command on); commands resume: they stay 0 (the latch)
    while the samples stream; STOP stops the stream, START streams again from the device's current tick
    (no second handshake) and the outputs follow again."""
    host, board, info = host(LOOP_RATE_HZ)
    _handshake(host, A)
    assert _outputs_become(board, A), board.outputs()
    assert wait_for(lambda: host.commands_sent > BOARD['BOARD_ARM_COMMANDS'] + 20, 2.0)   # armed
    host.reply = None
    time.sleep(0.005)
    stopped = host.last_command_at
    assert wait_for(lambda: board.outputs() == [0, 0, 0, 0], 1.0, poll_s=0.002), board.outputs()
    off_after = time.monotonic() - stopped
    watchdog_s = _watchdog_ticks(info.rate_hz) / info.rate_hz
    assert off_after < watchdog_s + WATCHDOG_MARGIN_S, \
        f'outputs off {off_after * 1e3:.0f} ms after the last command {STARVED}'
    assert off_after > watchdog_s - 2 / info.rate_hz, f'outputs off already {off_after * 1e3:.0f} ms after it'

    host.answer_with(A)
    count = len(host.samples)
    seen = _outputs_over(board, 0.5)
    assert all(o == [0, 0, 0, 0] for o in seen), [o for o in seen if o != [0, 0, 0, 0]][:3]
    assert len(host.samples) - count > 0.5 * 0.5 * info.rate_hz    # the samples streamed, answered

    host.reply = None
    host.send(host.frame(p.STOP))
    time.sleep(0.2)
    last = host.samples[-1][1]
    time.sleep(0.2)
    assert host.samples[-1][1] == last, 'samples after STOP'
    assert board.outputs() == [0, 0, 0, 0]

    host.answer_with(B)
    host.send(host.frame(p.START))
    assert wait_for(lambda: host.samples[-1][1] > last, 2.0)
    resumed = [tick for tick in host.ticks() if tick > last]
    assert resumed[0] > last + 0.1 * info.rate_hz        # the ticks went on while stopped: no new tick 0
    assert _outputs_become(board, B), board.outputs()


# -- serial_driver_node on the firmware ------------------------------------------------------------

@pytest.mark.graph
@pytest.mark.timing
def test_the_serial_driver_runs_the_firmware_and_its_safe_state_holds_the_outputs(boot):
    """serial_driver_node in process on the pty of the 100 Hz image with the 1 s watchdog (RELAXED: the
    subject is the driver, not the firmware's watchdog; with board.h's 30 ms a busy machine's late
    round trips through DDS tripped it in step 1 and the CCRs read 0) (the vehicle's default 8 channels
    and 4 coils; safe_volts 0.25 V, not 0, so that the CCRs tell the driver's safe state from the
    firmware's watchdog, which gives 0):

    1. configure checks INFO; activate streams at the rate; an allocation node's coil_command answers each
       sample and TIM4's CCRs follow its volts;
    2. the allocation falls silent: the driver reports its safe state ("no coil command for 30 ms") and the
       CCRs hold its safe_volts and stay there (the driver's 30 ms acts long before the image's 1 s
       watchdog, which its safe commands then keep from tripping: with board.h's 30 ms the two raced,
       the firmware's giving 0);
    3. deactivate lands (landing_volts 0, STOP: outputs 0); activate again streams without a second
       handshake and the outputs follow the commands again;
    4. a coil_command with a NaN volt latches the driver's safe state at once, with no gap in the
       commands: the CCRs then hold its safe_volts (this one is the driver's safe state, not the firmware);
    5. destroying the node switches the coils off (0) and sends STOP."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from maglev_msgs.msg import CoilCommand, SensorSample
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.lifecycle import TransitionCallbackReturn
    from rclpy.parameter import Parameter

    from maglev_common.node import SAMPLE_QOS
    from maglev_common.topics import COIL_COMMAND, GAP_SENSOR_VOLTS
    from maglev_hardware.serial_driver_node import SerialDriverNode

    board = boot(RELAXED, open_port=False)
    volts, safe, zeros = [1.0, 2.0, 3.0, 4.0], [0.25] * 4, [0, 0, 0, 0]
    rclpy.init()
    executor = SingleThreadedExecutor()
    spinner = threading.Thread(target=executor.spin, daemon=True)
    driver = None
    try:
        driver = SerialDriverNode(parameter_overrides=[
            Parameter('port', value=board.pty), Parameter('control_rate_hz', value=float(LOOP_RATE_HZ)),
            Parameter('configure_timeout_s', value=5.0),        # QEMU notices the opened pty within 1 s
            Parameter('safe_volts', value=safe), Parameter('landing_hold_s', value=0.1)])
        allocation = rclpy.create_node('allocation_node')
        observer = rclpy.create_node('observer')
        commands = allocation.create_publisher(CoilCommand, COIL_COMMAND, SAMPLE_QOS)
        state = {'volts': volts}          # None: silent
        samples, messages = [], []

        def answer(msg):
            samples.append((time.monotonic(), msg.sample))
            if state['volts'] is not None:
                commands.publish(CoilCommand(sample=msg.sample, volts=state['volts']))
        allocation.create_subscription(SensorSample, GAP_SENSOR_VOLTS, answer, SAMPLE_QOS)
        observer.create_subscription(DiagnosticArray, '/diagnostics',
                                     lambda m: messages.extend(s.message for s in m.status), 100)
        for node in (driver, allocation, observer):
            executor.add_node(node)

        def safe_states():
            return [m for m in messages if m.startswith('safe state')]

        # 1. configure, activate, the outputs follow the commands
        assert driver.trigger_configure() == TransitionCallbackReturn.SUCCESS, driver.diagnostics.message
        info = driver.info
        assert (info.channels, info.coils, info.rate_hz) == (8, 4, float(LOOP_RATE_HZ))
        assert all(info.dac_range[0] <= v <= info.dac_range[1] for v in volts + safe)
        dac = p.Converter(*info.dac_range, info.dac_bits, signed=False)
        expected, safe_codes = [dac.to_code(v) for v in volts], [dac.to_code(v) for v in safe]
        assert (expected, safe_codes) == ([819, 1638, 2457, 3276], [205] * 4)
        assert driver.trigger_activate() == TransitionCallbackReturn.SUCCESS
        spinner.start()
        assert wait_for(lambda: len(samples) > 50, 10.0), f'{len(samples)} samples'
        start = time.monotonic()
        time.sleep(1.0)
        rate = sum(1 for t, _ in samples if start <= t < start + 1.0)
        assert abs(rate - LOOP_RATE_HZ) <= RATE_TOLERANCE * LOOP_RATE_HZ, f'{rate} samples/s {STARVED}'
        assert _outputs_become(board, expected), board.outputs()
        assert not safe_states(), messages

        # 2. the allocation falls silent
        state['volts'] = None
        assert wait_for(lambda: [m for m in safe_states() if m.startswith('safe state: no coil command for 30 ms')],
                        2.0), messages
        assert _outputs_become(board, safe_codes), board.outputs()
        held = _outputs_over(board, 0.3)
        assert all(o == safe_codes for o in held), held

        # 3. land, and stream again
        assert driver.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
        assert board.outputs() == zeros
        before = len(samples)
        state['volts'] = volts
        assert driver.trigger_activate() == TransitionCallbackReturn.SUCCESS
        assert wait_for(lambda: len(samples) > before + 50, 5.0)
        assert samples[before][1] > BOARD['BOARD_HANDSHAKE_TICKS']     # no second handshake
        assert _outputs_become(board, expected), board.outputs()
        reported = len(safe_states())

        # 4. a NaN command: the driver's safe state at once
        state['volts'] = [1.0, float('nan'), 3.0, 4.0]
        assert wait_for(lambda: len(safe_states()) > reported, 2.0), messages
        assert 'must be 4 finite volts' in safe_states()[-1]
        assert _outputs_become(board, safe_codes), board.outputs()
        held = _outputs_over(board, 0.3)
        assert all(o == safe_codes for o in held), held       # answered every sample with safe_volts
    finally:
        executor.shutdown()
        if spinner.is_alive():
            spinner.join(timeout=5.0)
        if driver is not None:
            driver.destroy_node()          # coils off, STOP, port closed
        rclpy.shutdown()
    # 5. destroyed
    assert _outputs_become(board, zeros), board.outputs()
