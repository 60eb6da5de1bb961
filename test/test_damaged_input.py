"""Damaged input, property-based (hypothesis): every input is handled or refused with a named error.

- Serial byte streams into the driver's frame decoder: random bytes, frames cut at any point,
  corrupted bytes, garbage between frames; the decoder never raises and loses no intact frame.
- Payloads of any length into the frame parsers: a ConfigError naming the frame, never struct.error.
- Parameter values of the right type but any value, any length, into every node's parameters and
  model builder: the values are taken or refused with a ConfigError naming the node's field, never a
  traceback from inside numpy or a model.
"""

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from maglev_common.parameters import resolve
from maglev_common.validation import ConfigError
from maglev_controllers import config as controllers
from maglev_hardware import config as hardware
from maglev_hardware import protocol as p
from maglev_plant import config as plant
from maglev_sensors import config as sensors

INFO_SIZE = len(p.info_payload(p.DeviceInfo(version=p.VERSION, channels=1, coils=1, adc_bits=16, dac_bits=16, rate_hz=100.0,
                                            adc_range=(-1.0, 1.0), dac_range=(0.0, 1.0))))
PAYLOADS = {p.HELLO: st.just(b''), p.START: st.just(b''), p.STOP: st.just(b''),
            p.INFO: st.binary(min_size=INFO_SIZE, max_size=INFO_SIZE),
            p.SAMPLES: st.integers(0, 16).flatmap(lambda n: st.binary(min_size=4 + 2 * n, max_size=4 + 2 * n)),
            p.COMMAND: st.integers(0, 8).flatmap(lambda n: st.binary(min_size=4 + 2 * n, max_size=4 + 2 * n))}
FRAMES = st.sampled_from(sorted(p.TYPE_NAMES)).flatmap(
    lambda kind: st.tuples(st.just(kind), st.integers(0, 0xFFFF), PAYLOADS[kind]))


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=600), st.lists(st.integers(1, 64), min_size=1, max_size=20))
def test_random_bytes_in_any_pieces_never_break_the_decoder(data, pieces):
    decoder = p.FrameDecoder()
    frames, position = [], 0
    for size in pieces * (len(data) // max(sum(pieces), 1) + 1):
        frames += decoder.feed(data[position:position + size])
        position += size
    for frame in frames:   # whatever it returns is a whole frame of a known type
        assert frame.kind in p.TYPE_NAMES and len(frame.payload) <= p.MAX_PAYLOAD
        assert p.encode(frame.kind, frame.seq, frame.payload) in data


# Derandomized: the same examples on every run (a CRC-16 matching damaged bytes by chance, 1 in
# 65536 per damaged frame, is a frame the decoder cannot tell apart, and would make CI flaky).
@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.lists(st.tuples(FRAMES, st.binary(max_size=30)), min_size=1, max_size=12),
       st.integers(1, 50), st.data())
def test_every_intact_frame_among_garbage_and_damaged_frames_is_decoded_in_order(frames, piece, data):
    stream, sent = b'', []
    for (kind, seq, payload), garbage in frames:
        frame = p.encode(kind, seq, payload)
        if data.draw(st.booleans(), label='damage this frame'):
            cut = data.draw(st.integers(0, len(frame) - 1), label='cut at')
            frame = frame[:cut] + bytes([frame[cut] ^ 0xFF]) + frame[cut + 1:]
        else:
            sent.append((kind, seq, payload))
        stream += garbage + frame
    stream += bytes(300)   # what comes next flushes a length byte read from garbage
    decoder = p.FrameDecoder()
    got = []
    for i in range(0, len(stream), piece):
        got += [(f.kind, f.seq, f.payload) for f in decoder.feed(stream[i:i + piece])]
    remaining = iter(got)   # the intact frames, in order (garbage could hold a valid frame too)
    in_order = all(any(g == s for g in remaining) for s in sent)   # outside assert: pytest rewrites all()
    assert in_order, (sent, got)


@given(st.binary(max_size=80))
def test_a_payload_of_any_length_is_parsed_or_refused_naming_the_frame(payload):
    for parse, frame in ((p.parse_samples, 'samples'), (p.parse_command, 'command'), (p.parse_info, 'info')):
        try:
            parse(payload)
        except ConfigError as error:
            assert error.field == f'device.{frame}'


BUILDERS = {
    'plant_node': (plant.PLANT_PARAMETERS, plant.build_plant),
    'ball_plant_node': (plant.BALL_PLANT_PARAMETERS, plant.build_ball_plant),
    'beam_plant_node': (plant.BEAM_PLANT_PARAMETERS, plant.build_beam_plant),
    'plate_plant_node': (plant.PLATE_PLANT_PARAMETERS, plant.build_plate_plant),
    'gap_sensor_node': (sensors.GAP_SENSOR_PARAMETERS, sensors.build_gap_sensors),
    'accelerometer_node': (sensors.ACCELEROMETER_PARAMETERS, sensors.build_accelerometers),
    'measurement_node': (sensors.MEASUREMENT_PARAMETERS, sensors.build_measurement),
    'barrier_sensor_node': (sensors.BARRIER_PARAMETERS, sensors.build_barriers),
    'hall_sensor_node': (sensors.HALL_PARAMETERS, sensors.build_hall),
    'position_measurement_node': (sensors.POSITION_MEASUREMENT_PARAMETERS, sensors.build_position_measurement),
    'allocation_node': (controllers.ALLOCATION_PARAMETERS, controllers.build_allocation),
    'serial_driver_node': (hardware.DRIVER_PARAMETERS, hardware.check_driver),
    **{t.executable: (t.parameters, t.build) for t in controllers.controller_types().values()},
}


def _value(spec, draw):
    """A value of the spec's type: any number, any length, any string (not only the valid ones)."""
    number = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(spec.low, spec.high)
                       if math.isfinite(spec.low) and math.isfinite(spec.high) else st.floats(-1e3, 1e3))
    kind = spec.kind
    if kind == 'bool':
        return draw(st.booleans())
    if kind == 'int':
        return draw(st.integers(-10, 10 ** 6))
    if kind == 'float':
        return draw(number)
    if kind == 'str':
        return draw(st.sampled_from(spec.choices) if spec.choices and draw(st.booleans()) else st.text(max_size=8))
    if kind == 'strs':
        return draw(st.lists(st.sampled_from(['gap_1', 'gap_2', 'gap_3', 'gap_4', 'accel_1', 'heave', 'x']),
                             max_size=6))
    return draw(st.lists(number, max_size=9))


@pytest.mark.parametrize('node', sorted(BUILDERS))
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_any_parameter_value_is_taken_or_refused_naming_the_field(node, data):
    specs, build = BUILDERS[node]
    changed = data.draw(st.lists(st.sampled_from(specs), min_size=1, max_size=3, unique_by=lambda s: s.name))
    values = {spec.name: _value(spec, data.draw) for spec in changed}
    try:
        build(resolve(specs, values, node))
    except ConfigError as error:
        assert error.field and str(error).startswith(error.field), error
