"""MessageBuilder: the message its constructor would make, built without the constructor's defaults."""

import math

import pytest
from builtin_interfaces.msg import Time
from hypothesis import given, settings, strategies as st
from maglev_msgs.msg import CoilCommand, DofEffort, DofState, PlantTruth, SensorSample
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from maglev_common.messages import MessageBuilder, sample_stamp

finite = st.floats(allow_nan=False, allow_infinity=False)
values = st.lists(finite, min_size=0, max_size=6)
stamps = st.builds(lambda sec, nanosec: Time(sec=sec, nanosec=nanosec),
                   st.integers(0, 2**31 - 1), st.integers(0, 999_999_999))
headers = st.builds(lambda stamp, frame: Header(stamp=stamp, frame_id=frame), stamps,
                    st.text(st.characters(blacklist_characters='\x00', blacklist_categories=('Cs',)), max_size=12))
# (CDR strings end at a NUL and are UTF-8: no lone surrogates)
samples = st.integers(0, 2**63)


def _same(built, constructed):
    """Equal, and equal after a trip through CDR (the bytes themselves are not compared: rclpy leaves the
    alignment padding of a serialised message uninitialised)."""
    assert type(built) is type(constructed)
    assert built == constructed
    assert deserialize_message(serialize_message(built), type(built)) == constructed


@settings(max_examples=60, deadline=None)
@given(header=headers, sample=samples, effort=finite, reference=finite)
def test_a_built_effort_is_the_constructed_one(header, sample, effort, reference):
    fields = dict(header=header, sample=sample, dof='heave', effort=effort, reference=reference,
                  error=reference - effort if math.isfinite(reference - effort) else 0.0)
    _same(MessageBuilder(DofEffort)(**fields), DofEffort(**fields))


@settings(max_examples=60, deadline=None)
@given(header=headers, sample=samples, volts=values, position=values)
def test_built_sample_messages_are_the_constructed_ones(header, sample, volts, position):
    ids = [f'ch{i}' for i in range(len(volts))]
    cases = [
        (SensorSample, dict(header=header, sample=sample, channel_ids=ids, volts=volts)),
        (DofState, dict(header=header, sample=sample, names=ids[:len(position)], position=position,
                        velocity=position)),
        (CoilCommand, dict(header=header, sample=sample, volts=volts, safe_state=bool(sample % 2))),
        (Header, dict(stamp=header.stamp, frame_id=header.frame_id)),
        (Clock, dict(clock=header.stamp)),
    ]
    for msg_type, fields in cases:
        _same(MessageBuilder(msg_type)(**fields), msg_type(**fields))


def test_the_truth_with_every_field_is_the_constructed_one():
    fields = {name: [] for name, kind in PlantTruth.get_fields_and_field_types().items() if kind.startswith('sequence')}
    fields.update(header=Header(frame_id='base_link_frd'), sample=7, dof_names=['heave', 'roll'],
                  dof_position=[5e-3, 1e-4], at_stop=[False, True], added_mass=0.5)
    assert set(fields) == set(PlantTruth.get_fields_and_field_types())
    _same(MessageBuilder(PlantTruth)(**fields), PlantTruth(**fields))


def test_a_missing_or_unknown_field_is_named():
    build = MessageBuilder(DofEffort)
    with pytest.raises(TypeError, match='DofEffort needs every field and no other: missing error$'):
        build(header=Header(), sample=1, dof='heave', effort=1.0, reference=0.0)
    with pytest.raises(TypeError, match='missing error; unknown eror$'):
        build(header=Header(), sample=1, dof='heave', effort=1.0, reference=0.0, eror=0.0)


def test_a_message_laid_out_otherwise_is_built_by_its_constructor():
    class Other:
        __slots__ = ['_a', '_b', 'made_by']            # no _check_fields: not the generated layout

        def __init__(self, **kwargs):
            self.made_by = f'constructor {sorted(kwargs)}'

        @classmethod
        def get_fields_and_field_types(cls):
            return {'a': 'double', 'b': 'double'}

    assert MessageBuilder(Other)(a=1.0, b=2.0).made_by == "constructor ['a', 'b']"


def test_field_checks_apply_when_ros_asks_for_them(monkeypatch):
    monkeypatch.setenv('ROS_PYTHON_CHECK_FIELDS', '1')
    build = MessageBuilder(DofEffort)
    with pytest.raises(AssertionError):
        build(header=Header(), sample=1, dof='heave', effort='one', reference=0.0, error=0.0)
    monkeypatch.delenv('ROS_PYTHON_CHECK_FIELDS')
    assert MessageBuilder(DofEffort)(header=Header(), sample=1, dof='heave', effort=1.0, reference=0.0,
                                     error=0.0).effort == 1.0


@given(sample=st.integers(0, 10**9), rate=st.sampled_from([100.0, 250.0, 1000.0, 5000.0]))
def test_a_sample_stamp_is_the_one_rclpy_gives(sample, rate):
    from rclpy.time import Time as RclpyTime

    from maglev_common.timebase import sample_stamp_ns
    assert sample_stamp(sample, rate) == RclpyTime(nanoseconds=sample_stamp_ns(sample, rate)).to_msg()
