"""The DAQ firmware's core (firmware/core, built for the host by colcon: ./setup.sh) held against the host's
protocol (maglev_hardware.protocol) with the damaged-input generators of test_damaged_input: frames
either side encodes the other decodes, damage is skipped and counted alike, a frame whose CRC fails
is never acted on, a command of the wrong coil count is refused; and the device's timing contract
(the start handshake, the latch, the watchdog) tick by tick."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_damaged_input import FRAMES

from maglev_bringup.device import firmware as fw
from maglev_common.validation import ConfigError
from maglev_hardware import protocol as p

pytestmark = pytest.mark.firmware


@pytest.fixture(scope='module', autouse=True)
def core_library():
    """The host build of the core (the maglev_firmware package, built by ./setup.sh)."""
    return fw.library()


INFO = p.DeviceInfo(version=p.VERSION, channels=8, coils=4, adc_bits=16, dac_bits=12, rate_hz=5000.0,
                    adc_range=(-20.0, 20.0), dac_range=(0.0, 24.0))
WATCHDOG, STARTUP, ARM, HANDSHAKE, RESEND, HANDSHAKE_WATCHDOG = 3, 6, 5, 4, 7, 20


def _device(actuation=fw.NEXT_TICK, initial=(100, 200, 300, 400)):
    return fw.DeviceCore(INFO, actuation, watchdog_ticks=WATCHDOG, startup_ticks=STARTUP, arm_commands=ARM,
                         handshake_ticks=HANDSHAKE, resend_periods=RESEND,
                         handshake_watchdog_periods=HANDSHAKE_WATCHDOG, initial_codes=list(initial))


def _frame(kind, payload=b'', seq=0):
    return p.Frame(kind, seq, payload)


def _command(tick, codes):
    return _frame(p.COMMAND, p.command_payload(tick, codes))


def _sample(device, codes=(0,) * 8):
    """Sample the tick that began; returns the SAMPLES frame the device sent, decoded by the host."""
    assert device.sample(list(codes)) & fw.TX
    (frame,) = p.FrameDecoder().feed(device.tx)
    assert frame.kind == p.SAMPLES
    return p.parse_samples(frame.payload)


def _running(actuation=fw.NEXT_TICK):
    """A device past its start handshake (ticks 0..HANDSHAKE - 1 answered with codes 1..4), its clock
    started, at tick HANDSHAKE: sampled, not answered yet."""
    device = _device(actuation)
    flags = device.on_frame(_frame(p.START))
    for k in range(HANDSHAKE):
        assert flags & fw.TICK and device.tick == k
        _sample(device)
        flags = device.on_frame(_command(k, [1, 2, 3, 4]))
    assert flags & fw.CLOCK_START and device.mode == fw.RUNNING
    assert device.on_period() == fw.TICK and device.tick == HANDSHAKE
    _sample(device)
    return device


# -- frames both ways ---------------------------------------------------------------------------------------

@settings(max_examples=300, deadline=None)
@given(FRAMES)
def test_every_frame_is_encoded_to_the_same_bytes_and_each_side_decodes_the_others(frame):
    kind, seq, payload = frame
    host = p.encode(kind, seq, payload)
    assert fw.encode(kind, seq, payload) == host
    assert fw.crc16(host[2:-2]) == int.from_bytes(host[-2:], 'little')
    assert [(f.kind, f.seq, f.payload) for f in fw.FrameDecoder().feed(host)] == [frame]
    assert [(f.kind, f.seq, f.payload) for f in p.FrameDecoder().feed(fw.encode(kind, seq, payload))] == [frame]


def test_info_and_samples_are_what_the_host_parses():
    device = _device()
    assert device.on_frame(_frame(p.HELLO)) & fw.TX
    (info,) = p.FrameDecoder().feed(device.tx)
    assert info.kind == p.INFO and p.parse_info(info.payload) == INFO
    assert fw.info_payload(INFO) == p.info_payload(INFO)
    device.on_frame(_frame(p.START))
    assert _sample(device, [-32768, -1, 0, 1, 2, 3, 4, 32767]) == (0, (-32768, -1, 0, 1, 2, 3, 4, 32767))


# Derandomized as test_damaged_input's: a CRC-16 matching damaged bytes by chance (1 in 65536) would
# make the two decoders' common result flaky, not different.
@settings(max_examples=400, deadline=None, derandomize=True)
@given(st.lists(st.tuples(FRAMES, st.binary(max_size=40)), min_size=1, max_size=12),
       st.lists(st.integers(1, 80), min_size=1, max_size=8), st.data())
def test_damaged_and_truncated_streams_are_decoded_and_counted_alike_in_any_pieces(frames, pieces, data):
    stream = b''
    for (kind, seq, payload), garbage in frames:
        frame = p.encode(kind, seq, payload)
        damage = data.draw(st.sampled_from(['none', 'flip', 'truncate']), label='damage')
        if damage == 'flip':
            cut = data.draw(st.integers(0, len(frame) - 1), label='flip at')
            frame = frame[:cut] + bytes([frame[cut] ^ data.draw(st.integers(1, 255), label='bits')]) + frame[cut + 1:]
        elif damage == 'truncate':
            frame = frame[:data.draw(st.integers(0, len(frame) - 1), label='cut at')]
        stream += garbage + frame
    host, core = p.FrameDecoder(), fw.FrameDecoder()
    host_frames = host.feed(stream)                  # all at once
    core_frames, position, i = [], 0, 0
    while position < len(stream):                    # in pieces
        size = pieces[i % len(pieces)]
        core_frames += core.feed(stream[position:position + size])
        position, i = position + size, i + 1
    assert core_frames == host_frames
    assert core.stats == host.stats


@settings(max_examples=300, deadline=None)
@given(st.lists(st.integers(0, 4095), min_size=4, max_size=4), st.data())
def test_a_command_whose_crc_fails_is_never_acted_on(codes, data):
    device = _running()
    frame = bytearray(p.encode(p.COMMAND, 7, p.command_payload(device.tick, codes)))
    at = data.draw(st.integers(0, len(frame) - 1), label='damaged byte')
    frame[at] ^= data.draw(st.integers(1, 255), label='bits')
    before, counts = device.outputs, device.counts
    decoder = fw.FrameDecoder()
    for decoded in decoder.feed(bytes(frame)):   # CRC-16 detects every error within one byte: none decodes
        device.on_frame(decoded)
    assert decoder.stats.frames == 0
    device.on_period()
    assert device.outputs == before and device.counts['commands_taken'] == counts['commands_taken']
    assert device.last_missed


@given(st.integers(0, 20).filter(lambda n: n != INFO.coils))
def test_a_command_of_the_wrong_coil_count_is_refused(coils):
    device = _running()
    before = device.outputs
    assert device.on_frame(_command(device.tick, [7] * coils)) == fw.REFUSED
    assert device.counts['commands_refused'] == 1
    device.on_period()
    assert device.outputs == before and device.last_missed


def test_a_code_above_the_converters_range_and_a_tick_not_yet_sampled_are_refused():
    device = _running()
    assert device.on_frame(_command(device.tick, [4096, 0, 0, 0])) == fw.REFUSED    # 12-bit D/A
    assert device.on_frame(_command(device.tick + 1, [1, 1, 1, 1])) == fw.REFUSED
    assert device.counts['commands_refused'] == 2


# -- the timing contract ------------------------------------------------------------------------------------

def test_the_handshake_steps_its_ticks_on_the_answers_and_resends_the_waiting_sample():
    device = _device()
    assert device.on_period() == 0                                  # idle before START
    assert device.on_frame(_frame(p.START)) == fw.STARTED | fw.TICK and device.tick == 0
    _sample(device, [5] * 8)
    for _ in range(RESEND - 1):
        assert device.on_period() == 0
    assert device.on_period() == fw.TX                              # the waiting sample again
    (again,) = p.FrameDecoder().feed(device.tx)
    assert p.parse_samples(again.payload) == (0, (5,) * 8)
    assert device.on_frame(_command(0, [9, 9, 9, 9])) == fw.APPLIED | fw.TICK and device.tick == 1
    assert device.outputs == [9, 9, 9, 9]                           # latched at tick 1
    assert device.on_frame(_command(0, [8, 8, 8, 8])) == fw.LATE    # the repeat's answer has passed


def test_in_the_handshake_the_device_waits_for_ever_on_its_rest_outputs_but_not_on_a_command():
    device = _device()
    device.on_frame(_frame(p.START))
    _sample(device)
    for _ in range(10 * HANDSHAKE_WATCHDOG):         # tick 0 unanswered: the rest outputs, no watchdog
        assert not device.on_period() & fw.TRIPPED
    assert device.outputs == [100, 200, 300, 400] and device.tripped_tick is None
    device.on_frame(_command(0, [9, 9, 9, 9]))       # tick 1 sampled at once, its command in force
    _sample(device)
    trips = [bool(device.on_period() & fw.TRIPPED) for _ in range(HANDSHAKE_WATCHDOG)]
    assert trips == [False] * (HANDSHAKE_WATCHDOG - 1) + [True]   # the host went quiet: outputs off, latched
    assert device.outputs == [0, 0, 0, 0] and device.tripped_tick == 1
    assert device.on_frame(_command(1, [9, 9, 9, 9])) & fw.TICK     # the handshake goes on, the outputs stay off
    _sample(device)
    assert device.outputs == [0, 0, 0, 0]


def test_next_tick_latches_a_command_at_the_next_tick_and_holds_on_a_missed_deadline():
    device = _running()
    assert device.outputs == [1, 2, 3, 4]
    assert device.on_frame(_command(device.tick, [10, 20, 30, 40])) == fw.APPLIED
    assert device.outputs == [1, 2, 3, 4]                           # stored, not applied
    device.on_period()
    _sample(device)
    assert device.outputs == [10, 20, 30, 40] and not device.last_missed
    device.on_period()                                              # no command: a missed deadline
    _sample(device)
    assert device.outputs == [10, 20, 30, 40] and device.last_missed
    assert device.on_frame(_command(device.tick - 1, [50, 50, 50, 50])) == fw.LATE
    assert device.counts['missed_deadlines'] == 1 and device.counts['commands_late'] == 1


def test_on_arrival_applies_a_command_when_it_comes():
    device = _running(fw.ON_ARRIVAL)
    assert device.on_frame(_command(device.tick, [10, 20, 30, 40])) == fw.APPLIED
    assert device.outputs == [10, 20, 30, 40]


@pytest.mark.parametrize('armed', [False, True])
def test_the_watchdog_trips_after_its_allowance_and_latches_the_outputs_off_until_stop(armed):
    device = _running()
    if armed:   # ARM commands in time in all: from then on the short allowance
        for _ in range(ARM - HANDSHAKE):
            device.on_frame(_command(device.tick, [1, 2, 3, 4]))
            device.on_period()
            _sample(device)
    limit = WATCHDOG if armed else STARTUP
    for k in range(limit):
        flags = device.on_period()
        _sample(device)
        assert bool(flags & fw.TRIPPED) == (k == limit - 1)
    assert device.outputs == [0, 0, 0, 0] and device.tripped_tick == device.tick - 1
    device.on_frame(_command(device.tick, [1, 2, 3, 4]))            # a loop that wound up meanwhile
    device.on_period()
    _sample(device)
    assert device.outputs == [0, 0, 0, 0]                           # stays off
    assert device.on_frame(_frame(p.STOP)) == fw.STOPPED
    assert device.on_frame(_frame(p.START)) == fw.STARTED and device.tripped_tick is None   # afresh, no handshake
    device.on_period()
    _sample(device)
    device.on_frame(_command(device.tick, [1, 2, 3, 4]))
    device.on_period()
    assert device.outputs == [1, 2, 3, 4]


def test_stop_switches_the_outputs_off_and_the_ticks_go_on_without_samples_or_watchdog():
    device = _running()
    assert device.on_frame(_frame(p.STOP)) == fw.STOPPED and device.outputs == [0, 0, 0, 0]
    for _ in range(3 * STARTUP):
        assert device.on_period() == fw.TICK                        # no TRIPPED: the watchdog guards a stream
        assert device.sample([0] * 8) == 0                          # nothing sent
    assert device.on_frame(_command(device.tick, [1, 1, 1, 1])) == 0   # not streaming: ignored
    assert device.counts['missed_deadlines'] == 0


def test_a_configuration_out_of_range_is_refused_naming_it():
    with pytest.raises(ConfigError, match='1..64 and 1..64'):
        fw.DeviceCore(p.DeviceInfo(version=1, channels=0, coils=4, adc_bits=16, dac_bits=16, rate_hz=1.0,
                                   adc_range=(0.0, 1.0), dac_range=(0.0, 1.0)), fw.NEXT_TICK, 1, 1, 1, 1, 1, 1,
                      [0] * 4)
    with pytest.raises(ConfigError, match='refused its configuration'):
        fw.DeviceCore(INFO, fw.NEXT_TICK, watchdog_ticks=5, startup_ticks=4, arm_commands=1, handshake_ticks=1,
                      resend_periods=1, handshake_watchdog_periods=1, initial_codes=[0] * 4)
