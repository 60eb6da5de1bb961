"""Dead and frozen sensor channels: the checks, and what a run does when one is found."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from maglev_bringup.compile.scenario import compile_scenario
from maglev_bringup.run.graph import run_graph
from maglev_bringup.simulate.closed_loop import ClosedLoop
from maglev_common.validation import ConfigError
from maglev_sensors.adc import AdcChannel
from maglev_sensors.channel_health import ChannelHealth


def _health(frozen=20):
    return ChannelHealth(['gap_1', 'gap_2'], 0.05, 9.99, frozen)


def test_a_channel_at_zero_volts_is_dead_and_the_fault_latches():
    health = _health()
    assert health.check([6.0, 7.0], 0.0) == ''
    fault = health.check([6.0, 0.0], 0.004)
    assert fault.startswith('gap_2 dead: 1 reading(s) in a row at or below 0.05 V') and 't = 0.004 s' in fault
    assert health.check([6.0, 7.0], 0.008) == fault   # latched: a recovered reading does not clear it


def test_a_corner_driven_past_its_sensors_range_is_railed_and_a_drop_to_zero_is_dead():
    """A lost signal drops to 0 V at once; a corner driven past the range gets there through the readings
    in between (at most ~2 V a sample), and stays there without being called dead."""
    health = ChannelHealth(['gap_1', 'gap_2'], 0.05, 9.99, 20, dead_step_volts=3.0)
    readings = [6.0, 4.5, 3.0, 1.4, 0.0, 0.0, 0.0, 0.0, 0.6, 2.0, 4.0, 6.0]
    for k, v in enumerate(readings):
        assert health.check([v, 6.0 + 0.01 * k], k * 4e-3) == ''
    fault = health.check([0.0, 5.9], 0.048)   # 6.0 V to 0 V in one sample
    assert fault.startswith('gap_1 dead: 1 reading(s) in a row') and 't = 0.048 s' in fault


def test_an_impact_that_rails_an_accelerometer_briefly_is_not_a_dead_channel():
    health = ChannelHealth(['accel_1'], 0.05, 4.99, 20, dead_samples=5)
    readings = [2.5, 0.0, 0.0, 2.6, 2.4] + [0.0] * 4 + [2.5] + [0.0] * 5
    faults = [health.check([v], k * 1e-3) for k, v in enumerate(readings)]
    assert faults[:-1] == [''] * (len(readings) - 1)   # four railed readings in a row are not yet five
    assert faults[-1].startswith('accel_1 dead: 5 reading(s) in a row')


def test_a_repeated_reading_is_frozen_at_the_count_and_not_before():
    health = _health(frozen=5)
    for k in range(4):
        assert health.check([6.0, 7.0 + k], k * 1e-3) == ''
    assert health.check([6.0, 7.5], 4e-3).startswith('gap_1 frozen: 5 identical readings of 6.0000 V')


def test_a_clipped_reading_is_never_frozen_and_zero_turns_the_check_off():
    clipped, off = _health(frozen=3), _health(frozen=0)
    top = AdcChannel(0.0, 10.0, 12).convert(11.0)   # the top code, 9.9976 V
    for k in range(50):
        assert clipped.check([top, 7.0 + k], k * 1e-3) == ''
        assert off.check([6.0, 7.0], k * 1e-3) == ''


def test_thresholds_out_of_order_are_refused_by_name():
    with pytest.raises(ConfigError, match='measurement_node.gap_clipped_volts: must be above dead_volts'):
        ChannelHealth(['gap_1'], 1.0, 0.5, 20, field='measurement_node.gap_')


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.floats(1.0, 9.0))
def test_a_healthy_noisy_channel_through_the_12_bit_converter_never_trips(seed, volts):
    """The seed-001 gap sensors' 5 mV noise (about two codes) over 5,000 samples at a still gap."""
    rng, adc = np.random.default_rng(seed), AdcChannel(0.0, 10.0, 12)
    health = ChannelHealth(['gap_1'], 0.05, 9.99, 20)
    for k, noise in enumerate(rng.standard_normal(5000) * 0.005):
        assert health.check([adc.convert(volts + noise)], k * 1e-3) == ''


@pytest.mark.parametrize('channel, kind, detected, named', [
    ('gap_1', 'dropout', 1000, 'gap_1 dead'), ('gap_2', 'stuck', 1018, 'gap_2 frozen'),
    ('accel_3', 'dropout', 1019, 'accel_3 dead'), ('accel_4', 'stuck', 1018, 'accel_4 frozen')])
def test_a_sensor_fault_ends_the_run_naming_the_channel(scenario_file, channel, kind, detected, named):
    """The fault is injected at 1 s (sample 1000 at 1 kHz).  A dead gap sensor is found on its first
    reading, a dead accelerometer after 20 ms (its 20th reading at 0 V, sample 1019); a stuck channel
    repeats the reading of sample 999, so its 20th identical reading is sample 1018.  The record
    holds the samples before."""
    plan = compile_scenario(scenario_file('costa_sensor_offset', duration_s=2.0, disturbances=None, metrics=None,
                                          sensor_faults={channel: [{'time_s': 1.0, 'kind': kind}]}))
    loop = ClosedLoop(plan)
    arrays = loop.run().arrays()
    assert named in loop.failure and f'sensor fault at sample {detected}:' in loop.failure
    assert arrays['sample'][-1] == detected - 1


def test_ideal_sensors_have_no_frozen_check(scenario_file):
    plan = compile_scenario(scenario_file('costa_heave_step', duration_s=0.5, metrics=None))
    assert plan.node('measurement_node').parameters['frozen_samples'] == 0


@pytest.mark.graph
def test_the_measurement_node_goes_silent_on_a_dead_sensor_and_the_run_names_it(scenario_file, tmp_path):
    plan = compile_scenario(scenario_file('costa_sensor_offset', duration_s=0.6, disturbances=None, metrics=None,
                                          timeouts={'command_s': 1.0},
                                          sensor_faults={'gap_3': [{'time_s': 0.3, 'kind': 'dropout'}]}))
    result = run_graph(plan, str(tmp_path), composed=True)
    assert not result.completed
    assert 'lockstep stalled at sample 300: measurement (measurement_node) went silent after sample 299' \
        in result.failure, result.failure
    assert 'safe state: sensor fault' in result.failure and 'gap_3 dead' in result.failure
    assert result.record.arrays()['sample'][-1] == 299
