"""Message accounting: sample numbers read from serialised messages, ledgers and the audit."""

import pytest
from hypothesis import given, settings, strategies as st
from maglev_msgs.msg import CoilCommand, DofEffort, DofState, PlantTruth, SensorSample
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from maglev_bringup.analysis.accounting import TopicLedger, audit, cdr_sample, clock_sample
from maglev_common.timebase import sample_stamp_ns, split_ns


@pytest.mark.parametrize('msg_type', [PlantTruth, SensorSample, DofState, DofEffort, CoilCommand])
@pytest.mark.parametrize('frame_id', ['', 'a', 'base_link_frd', 'x' * 13])
def test_the_sample_number_is_read_from_the_serialised_message(msg_type, frame_id):
    """Every alignment of the uint64 after the header's frame_id string."""
    msg = msg_type(sample=2 ** 40 + 12345)
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = 7, 999
    assert cdr_sample(serialize_message(msg)) == 2 ** 40 + 12345


def test_clock_messages_give_their_control_sample():
    for rate, k in ((5000.0, 24_995), (1000.0, 6000), (250.0, 1)):
        sec, nanosec = split_ns(sample_stamp_ns(k, rate))
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = sec, nanosec
        data = serialize_message(msg)
        assert clock_sample(data, rate) == k


def test_not_a_cdr_message_is_refused_by_name():
    with pytest.raises(ValueError, match='not a CDR message'):
        cdr_sample(b'\x07\x07' + bytes(30))


def test_a_ledger_knows_how_far_it_is_complete_and_what_is_missing():
    ledger = TopicLedger('/maglev/truth')
    for k in [0, 1, 2, 3, 4, 6, 7, 9, 3]:
        ledger.add(k)
    assert ledger.complete_through == 4 and ledger.repeats == 1
    assert ledger.missing(11) == [(5, 5), (8, 8), (10, 11)]
    clock = TopicLedger('/clock', every=5)
    for k in (0, 5, 10, 20):
        clock.add(k)
    assert clock.complete_through == 14        # samples 0..14 have had their /clock
    assert clock.missing(25) == [(15, 15), (25, 25)] and clock.unexpected(25) == []


def test_the_audit_names_every_shortfall_duplicate_and_gap():
    complete, short, doubled = TopicLedger('/maglev/dof_state'), TopicLedger('/maglev/coil_command'), \
        TopicLedger('/maglev/gap_state')
    for k in range(101):
        complete.add(k)
        doubled.add(k)
        if k < 90:
            short.add(k)
    messages, problems = audit([complete, short, doubled], 100, {
        '/maglev/dof_state': (101, 0), '/maglev/coil_command': (101, 0), '/maglev/gap_state': (102, 0)})
    assert messages['/maglev/coil_command'] == {'published': 101, 'republished': 0, 'recorded': 90,
                                                'repeats_dropped': 0}
    assert problems == ['/maglev/coil_command: samples 90-100 missing',
                        '/maglev/coil_command: 101 published, 90 recorded (not recorded)',
                        '/maglev/gap_state: 102 published, 101 recorded (duplicate publications)']
    _, problems = audit([complete], 100, {})
    assert problems == ['/maglev/dof_state: no publisher reported its count']
    assert audit([complete], 100, {'/maglev/dof_state': (101, 3)})[1] == []


@settings(max_examples=300, deadline=None)
@given(st.lists(st.integers(0, 60), max_size=80), st.sampled_from([1, 3, 5]), st.integers(-1, 70))
def test_a_ledger_answers_as_the_set_of_samples_it_was_given(samples, every, last):
    """The ranges the ledger keeps (a long run costs a few entries, not one per sample) answer every
    question as the plain set of the samples would."""
    ledger, held = TopicLedger('/t', every), set()
    for sample in samples:
        assert ledger.add(sample) == (sample not in held)
        held.add(sample)
    assert ledger.count == len(held) and ledger.repeats == len(samples) - len(held)
    expected = range(0, last + 1, every)
    through = 0
    while through in held:
        through += every
    assert ledger.complete_through == through - 1
    missing = [k for k in expected if k not in held]
    assert [k for a, b in ledger.missing(last) for k in range(a, b + 1, every)] == missing
    assert ledger.unexpected(last) == sorted(k for k in held if k > last or k % every)
    assert ledger.last_held == max(held, default=-1)


def test_a_long_run_keeps_one_range_per_topic():
    ledger = TopicLedger('/maglev/truth')
    for k in range(450_000):      # 30 minutes at 250 Hz
        ledger.add(k)
    assert ledger._ranges == [[0, 449_999]] and ledger.complete_through == 449_999
