"""The vehicle's compiled closed loop gives the Python loop's record exactly, and its failures."""

import numpy as np
import pytest

from maglev_bringup.compile.scenario import compile_scenario
from maglev_bringup.simulate.closed_loop import ClosedLoop, compile_kernels
from maglev_bringup.simulate.compiled_loop import sample_times
from maglev_common.timebase import sample_stamp_ns, split_ns, stamp_seconds


def _both(path, changes=()):
    plan = compile_scenario(path, list(changes))
    python, compiled = ClosedLoop(plan, compiled=False), ClosedLoop(plan)
    return python.run().arrays(), python.failure, compiled.run().arrays(), compiled.failure


@pytest.mark.parametrize('scenario, changes', [
    ('costa_heave_step', [('duration_s', 3.5)]),                       # ideal sensors, 5 kHz, exact inverse
    ('costa_sensor_offset', []),                                        # noise, 12-bit A/D, gap offset
    ('costa_sensor_offset_rigid', [('duration_s', 2.5)]),               # min-max allocation, 3 DOF
    ('costa_sensor_offset_siso', [('duration_s', 2.0)]),                # corner loops, pass-through
    ('costa_heave_step_coils', [('duration_s', 3.5)]),                  # coil dynamics
    ('costa_payload_step', [])],                                        # added mass
    ids=['ideal 5 kHz', 'modelled sensors', 'rigid set', 'SISO set', 'coil dynamics', 'payload'])
def test_the_compiled_loop_is_the_python_loop_sample_for_sample(scenario, changes):
    python, python_failure, compiled, compiled_failure = _both(f'config/scenarios/{scenario}.yaml', changes)
    assert python.keys() == compiled.keys()
    for column in python:
        assert python[column].shape == compiled[column].shape, column
        assert np.array_equal(python[column], compiled[column]), column
    assert python_failure == compiled_failure == ''


@pytest.mark.parametrize('changes', [
    [('sensor_faults', {'gap_2': [{'time_s': 1.0, 'kind': 'stuck'}]})],
    [('sensor_faults', {'accel_3': [{'time_s': 0.5, 'kind': 'stuck'}, {'time_s': 0.52, 'kind': 'ok'}],
                        'gap_1': [{'time_s': 1.5, 'kind': 'dropout'}]})],
    [('disturbances', {'added_mass': [{'time_s': 0.5, 'value_kg': 200.0}]}), ('metrics', {})]],
    ids=['stuck gap sensor', 'accelerometer stuck then ok, gap dropout', '200 kg: lost'])
def test_failures_end_both_loops_at_the_same_sample_with_the_same_words(changes):
    python, python_failure, compiled, compiled_failure = _both('config/scenarios/costa_sensor_offset.yaml',
                                                               [('duration_s', 2.0)] + changes)
    assert python_failure == compiled_failure
    assert np.array_equal(python['sample'], compiled['sample'])
    assert all(np.array_equal(python[c], compiled[c]) for c in python)


def test_a_plant_that_leaves_the_physical_range_is_named_the_same_way(scenario_file):
    """A 200 kN upward heave force pulls the vehicle through its rail stop (the contact model yields)."""
    path = scenario_file('costa_sensor_offset', duration_s=1.0, metrics=None,
                         disturbances={'torque': {'heave': [{'time_s': 0.3, 'value': -2.0e5}]}})
    python, python_failure, compiled, compiled_failure = _both(path)
    assert python_failure.startswith('the plant left the physical range at sample')
    assert compiled_failure == python_failure and np.array_equal(python['true_position'], compiled['true_position'])


def test_sample_times_are_the_stamps_seconds():
    for rate in (250.0, 1000.0, 3000.0, 5000.0):
        expected = [stamp_seconds(*split_ns(sample_stamp_ns(k, rate))) for k in range(20001)]
        assert np.array_equal(sample_times(20001, rate), expected)


def test_other_rigs_and_controllers_run_the_python_loop():
    for scenario in ('mota_ball_redesign', 'costa_sensor_offset_hinf', 'dasilva_plate_decoupled'):
        plan = compile_scenario(f'config/scenarios/{scenario}.yaml')
        assert ClosedLoop(plan).compiled_loop() is None
        with pytest.raises(ValueError, match=f"scenario '{scenario}' .* is not a vehicle plan with RLQ"):
            compile_kernels(plan)


def test_a_compiled_record_answers_as_a_row_record():
    plan = compile_scenario('config/scenarios/costa_sensor_offset.yaml', [('duration_s', 0.5), ('metrics', {}),
                                                                      ('disturbances', {})])
    python, compiled = ClosedLoop(plan, compiled=False).run(), ClosedLoop(plan).run()
    assert compiled.complete_samples() == python.complete_samples() == list(range(501))
