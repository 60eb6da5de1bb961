"""Measurement processing against the seed's printed matrices and coefficients."""

import control
import numpy as np
import pytest

from maglev_common.discrete import DiscreteFilter
from maglev_common.coordinates import four_corner_geometry
from maglev_common.parameters import resolve
from maglev_common.validation import ConfigError
from maglev_sensors.config import (GAP_OFFSETS, GAP_SLOPES, MEASUREMENT_PARAMETERS, build_measurement,
                                   hand_over_measurement)
from maglev_sensors.measurement import (MeasurementProcessor, check_velocity_filter, gap_to_dof_matrix,
                                        velocity_filter_coefficients)

SENSORS = four_corner_geometry(0.497 / 2, 0.513 / 2)


def test_gap_to_dof_matrix_is_the_seeds():
    printed = [[0.25, 0.25, 0.25, 0.25],
               [-1.00604, -1.00604, 1.00604, 1.00604],
               [0.97466, -0.97466, -0.97466, 0.97466],
               [-1.00604, 1.00604, -1.00604, 1.00604]]
    np.testing.assert_allclose(gap_to_dof_matrix(SENSORS), printed, atol=1e-5)


def test_rigid_transform_is_the_first_three_rows():
    rigid = gap_to_dof_matrix(four_corner_geometry(0.497 / 2, 0.513 / 2, ('heave', 'roll', 'pitch')))
    np.testing.assert_allclose(rigid, np.array(gap_to_dof_matrix(SENSORS))[:3], atol=1e-12)


def test_velocity_filter_has_the_coefficients_of_eq_2_6_at_5_khz():
    f = DiscreteFilter.from_continuous(control.tf([1.0], [1.0, 8.0]), 5000.0)
    assert -f.a[1] == pytest.approx(0.998401279, abs=1e-9)
    assert f.b[0] == pytest.approx(9.992006e-5, rel=1e-6)
    assert f.b[1] == pytest.approx(9.992006e-5, rel=1e-6)


def test_a_velocity_filter_handed_over_is_the_one_designed_and_is_checked_against_cutoff_and_rate():
    values = resolve(MEASUREMENT_PARAMETERS, {'control_rate_hz': 5000.0}, 'measurement_node')
    handed = hand_over_measurement(values)
    assert handed['velocity_filter'] == 'handed_over'
    designed, built = build_measurement(values), build_measurement(handed)
    assert [(f.b, f.a) for f in built.velocity_filters] == [(f.b, f.a) for f in designed.velocity_filters]
    b, a = velocity_filter_coefficients(8.0, 5000.0)
    with pytest.raises(ConfigError, match=r'measurement_node.velocity_filter: numerator .* are not 1/\(s \+ 8\) '
                                          r'discretised by Tustin at 1000 Hz'):
        build_measurement(dict(handed, control_rate_hz=1000.0))
    with pytest.raises(ConfigError, match='f: numerator .* must have two coefficients each'):
        check_velocity_filter(b[:1], a, 8.0, 5000.0, 'f')
    with pytest.raises(ConfigError, match='measurement_node.velocity_filter: tustin computes the coefficients'):
        build_measurement(dict(handed, velocity_filter='tustin'))


def test_plain_integrator_recovers_velocity_of_a_constant_acceleration():
    f = DiscreteFilter.from_continuous(control.tf([1.0], [1.0, 0.0]), 1000.0)
    v = [f.step(2.0) for _ in range(1000)]
    assert v[-1] == pytest.approx(2.0 * 0.9995, rel=1e-9)   # trapezoid from a zero previous sample


def test_high_pass_integrator_does_not_drift_on_a_dc_error():
    """Fig. 2.8: a DC acceleration error integrates to a ramp, the 1/(s+w_c) estimate stays bounded."""
    f = DiscreteFilter.from_continuous(control.tf([1.0], [1.0, 8.0]), 1000.0)
    v = [f.step(0.004) for _ in range(20000)]
    assert v[-1] == pytest.approx(0.004 / 8.0, rel=1e-3)


def _processor(rate=1000.0, **kwargs):
    return MeasurementProcessor(gap_slopes=GAP_SLOPES, gap_offsets=GAP_OFFSETS,
                                accel_sensitivities=[0.88, 0.90, 0.88, 0.89], sensor_geometry=SENSORS,
                                sample_rate_hz=rate, **kwargs)


def test_reference_is_the_start_up_mean_and_velocity_follows_acceleration():
    m = _processor(cutoff_rad_s=0.0, reference_time_s=0.1)
    gap_volts = [(5e-3 - c) / k for k, c in zip(GAP_SLOPES, GAP_OFFSETS)]
    rest = [2.5, 2.51, 2.49, 2.5]
    for i in range(100):
        wobble = 0.01 * (-1) ** i
        state = m.update(i * 1e-3, gap_volts, [r + wobble for r in rest])
        assert state.calibrating and state.dof_velocity == [0.0] * 4
    np.testing.assert_allclose(m.reference_volts, rest, atol=1e-12)
    np.testing.assert_allclose(state.dof_position, [5e-3, 0, 0, 0], atol=1e-12)
    # 1 m/s^2 downward on every corner for 0.1 s: heave rate ~0.1 m/s.
    for i in range(100):
        state = m.update(0.1 + i * 1e-3, gap_volts, [r - s / 9.807 for r, s in zip(rest, [0.88, 0.90, 0.88, 0.89])])
    assert state.dof_velocity[0] == pytest.approx(0.0995, rel=1e-6)
    np.testing.assert_allclose(state.dof_velocity[1:], 0.0, atol=1e-12)


def test_scheduled_offset_is_added_to_the_measured_gap():
    from maglev_common.schedule import StepSchedule
    m = _processor(gap_offsets_schedule={3: StepSchedule('x', 0.0, [2.0], [-0.6e-3])})
    volts = [(5e-3 - c) / k for k, c in zip(GAP_SLOPES, GAP_OFFSETS)]
    assert m.gaps_from_volts(volts, 1.999)[3] == pytest.approx(5e-3)
    assert m.gaps_from_volts(volts, 2.0)[3] == pytest.approx(4.4e-3)


def test_wrong_channel_count_names_the_inputs():
    with pytest.raises(ValueError, match='measurement.inputs: expected 4 gap'):
        _processor().update(0.0, [1.0, 2.0, 3.0], [2.5] * 4)
