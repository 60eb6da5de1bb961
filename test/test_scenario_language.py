"""Ramps, sensor faults and k_v mismatch: from the scenario file to the models."""

import numpy as np
import pytest

from maglev_bringup.analysis.metrics import compute_metrics
from maglev_bringup.compile.scenario import compile_scenario
from maglev_bringup.simulate.closed_loop import ClosedLoop
from maglev_common.schedule import StepSchedule
from maglev_common.validation import ConfigError
from maglev_sensors.faults import ChannelFaults


def test_ramp_schedule_interpolates_then_holds():
    s = StepSchedule('r', 7.5e-3, [2.0, 4.0], [5.0e-3, 6.0e-3], [0.5, 0.0])
    assert s.value_at(1.99) == 7.5e-3
    assert s.value_at(2.25) == pytest.approx(6.25e-3)
    assert s.value_at(2.5) == 5.0e-3 and s.value_at(3.9) == 5.0e-3
    assert s.value_at(4.0) == 6.0e-3


def test_a_ramp_overlapping_the_next_step_is_rejected():
    with pytest.raises(ConfigError, match=r'r.ramps_s\[0\]: a ramp must end before the next step starts'):
        StepSchedule('r', 0.0, [1.0, 1.2], [1.0, 2.0], [0.5, 0.0])


def test_stuck_holds_the_last_healthy_reading_and_dropout_reads_zero():
    faults = ChannelFaults('f', {1: ([1.0, 2.0, 3.0], ['stuck', 'ok', 'dropout'])})
    assert faults.apply(0.5, [1.0, 2.0]) == [1.0, 2.0]
    assert faults.apply(1.5, [1.1, 2.5]) == [1.1, 2.0]
    assert faults.apply(2.5, [1.2, 2.7]) == [1.2, 2.7]
    assert faults.apply(3.5, [1.3, 2.9]) == [1.3, 0.0]


def _run(path):
    plan = compile_scenario(path)
    arrays = ClosedLoop(plan).run().arrays()
    return plan, arrays, compute_metrics(arrays, plan)


def test_heave_follows_a_reference_ramp(scenario_file):
    path = scenario_file('costa_heave_step', control_rate_hz=1000.0, duration_s=3.5, disturbances=None,
                         references={'heave': [{'time_s': 1.0, 'value': 5.0e-3, 'ramp_s': 1.0}]},
                         metrics=None)
    _, arrays, metrics = _run(path)
    t = arrays['time']
    np.testing.assert_allclose(arrays['reference'][t == 1.5, 0], 6.25e-3)
    assert metrics['stable'] and metrics['signals']['heave']['final'] == pytest.approx(5e-3, abs=1e-5)
    # A ramp is tracked with a lag of a few tenths of a mm, far less than a step's overshoot.
    during = (t > 1.2) & (t < 2.0)
    assert np.max(np.abs(arrays['measured_position'][during, 0] - arrays['reference'][during, 0])) < 0.3e-3


def test_coil_kv_changes_the_plant_only(scenario_file):
    plan = compile_scenario(scenario_file('costa_sensor_offset', coil_kv=[7.22e-4] * 4))
    assert plan.node('plant_node').parameters['magnet_kv'] == [7.22e-4] * 4
    assert plan.node('allocation_node').parameters['magnet_kv'] == [6.0e-4, 7.2e-4, 6.1e-4, 7.8e-4]


@pytest.mark.parametrize('changes, message', [
    ({'coil_kv': [7e-4, 7e-4]}, 'coil_kv: has 2 elements, 4 are required'),
    ({'sensor_faults': {'gap_2': [{'time_s': 1.0, 'kind': 'broken'}]}},
     "sensor_faults.gap_2[0].kind: 'broken' is not one of 'ok', 'stuck', 'dropout'"),
    ({'sensor_faults': {'accel_9': []}}, 'sensor_faults.accel_9: unknown key'),
    ({'references': {'roll': [{'time_s': 1.0, 'value': 0.001, 'ramp_s': -1.0}]}},
     'references.roll[0].ramp_s: -1 is outside the allowed range [0, inf] s'),
])
def test_bad_scenario_language_is_named(scenario_file, changes, message):
    with pytest.raises(ConfigError) as info:
        compile_scenario(scenario_file('costa_sensor_offset', **changes))
    assert str(info.value).startswith(message)
