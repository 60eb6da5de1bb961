"""Seed 000: the beam's linear model and the three PID tunings against Tables 7 and 8."""

import control
import numpy as np
import pytest

from maglev_controllers.pid import PidController, beam_linear_model, beam_transfer_function, closed_loop
from maglev_sensors.config import HALL_TABLE_ANGLES, HALL_TABLE_VOLTS
from maglev_sensors.hall_sensor import HallSensor, calibration_line

TABLE_6 = (0.15, 0.23, 0.014, 0.967, 3.0e-7, 1.6, 0.96e-3, 9.81, 0.001)
H = 23.57


def _plant():
    a, b, _ = beam_linear_model(*TABLE_6)
    return beam_transfer_function(a, b)


def test_linear_plant_is_eq_7_5():
    num, den = control.tfdata(_plant())
    assert num[0][0][-1] == pytest.approx(736.0, rel=1e-3)
    assert list(den[0][0]) == pytest.approx([1.0, 1667.0, 42.56, 70940.0], rel=2e-3)   # the seed rounds


@pytest.mark.parametrize('gains, poles', [
    ((0.44, 0.91, 0.052), [-1666.5, -0.17 + 6.86j, -0.17 - 6.86j, -0.20]),
    ((26.48, 148.8, 0.93), [-1657.43, -2.16 + 17.08j, -2.16 - 17.08j, -5.26]),
    ((37.15, 87.09, 3.82), [-1626.5, -23.47, -14.26, -2.78]),
], ids=['tuning 1 (Z-N)', 'tuning 2', 'tuning 3'])
def test_closed_loop_poles_are_table_8(gains, poles):
    computed = sorted(closed_loop(_plant(), *gains, H).poles(), key=lambda p: (p.real, p.imag))
    for got, want in zip(computed, sorted(poles, key=lambda p: (p.real, p.imag))):
        assert abs(got - want) < 0.05 * abs(want) + 0.02


def test_tuning_3_step_metrics_are_table_7():
    """M_p 10.6 %, T_r 0.036 s (10-90 %, MATLAB stepinfo), T_s 0.86 s (2 %)."""
    info = control.step_info(closed_loop(_plant(), 37.15, 87.09, 3.82, H), T=np.linspace(0, 5, 50001))
    assert info['Overshoot'] == pytest.approx(10.6, abs=0.3)
    assert info['RiseTime'] == pytest.approx(0.036, rel=0.03)
    assert info['SettlingTime'] == pytest.approx(0.86, rel=0.02)


def test_hall_line_of_table_5_is_eq_7_1_and_the_model_keeps_its_residuals():
    slope, offset = calibration_line(HALL_TABLE_ANGLES, HALL_TABLE_VOLTS)
    assert (round(slope, 2), round(offset, 2)) == (23.58, 1.65)
    sensor = HallSensor(HALL_TABLE_ANGLES, HALL_TABLE_VOLTS)
    residuals = [sensor.output(a) - (slope * a + offset) for a in HALL_TABLE_ANGLES]
    assert max(map(abs, residuals)) == pytest.approx(0.0369, abs=5e-4)   # docs/seeds/000_rabelo_beam.md: max |residual| 37 mV
    assert HallSensor(HALL_TABLE_ANGLES, HALL_TABLE_VOLTS, linear=True).output(0.01) == \
        pytest.approx(slope * 0.01 + offset)


def test_pid_has_no_derivative_kick_and_stops_integrating_when_saturated():
    pid = PidController(kp=1.0, ki=10.0, kd=0.5, sensor_gain=H, sample_rate_hz=1000.0, derivative_cutoff_rad_s=1000.0,
                        bias=0.1, min_output=0.0, max_output=0.2)
    assert pid.step(0.001, 0.001) == pytest.approx(0.1)        # at rest: the bias
    kick = pid.step(0.0011, 0.001)                              # set-point step: P only, no D kick
    assert kick == pytest.approx(0.1 + H * 0.0001 + 10.0 * 0.5e-3 * H * 0.0001, rel=1e-9)
    for _ in range(2000):                                       # a large error saturates the output ...
        assert pid.step(0.1, 0.001) == 0.2
    assert pid.step(0.001, 0.001) == pytest.approx(0.1 + 10.0 * 0.5e-3 * H * 0.099, rel=0.05)   # ... no windup
