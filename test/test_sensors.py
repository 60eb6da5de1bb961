"""Sensor models: calibration inverses, A/D clipping and quantisation, accelerometer scale."""

import numpy as np
import pytest

from maglev_sensors.accelerometer import AccelerometerArray
from maglev_sensors.adc import AdcChannel
from maglev_sensors.config import ACCEL_SENSITIVITIES, GAP_OFFSETS, GAP_SLOPES
from maglev_sensors.gap_sensor import GapSensorArray


def test_gap_volts_invert_the_annex_b_lines():
    volts = GapSensorArray(GAP_SLOPES, GAP_OFFSETS).measure([5.53e-3, 4.94e-3, 5.73e-3, 5.99e-3])
    # Table C.2: 6.90, 7.90, 6.90, 7.10 V at those gaps.
    np.testing.assert_allclose(volts, [6.90, 7.90, 6.90, 7.10], atol=0.01)


def test_sensor_2_clips_at_10_volts_at_the_rest_gap():
    sensors = GapSensorArray(GAP_SLOPES, GAP_OFFSETS, adc=AdcChannel(0.0, 10.0, 12))
    volts = sensors.measure([7.5e-3] * 4)
    assert volts[1] == pytest.approx(10.0 - 10.0 / 4096)
    assert volts[0] < 9.8


def test_quantisation_step_is_one_lsb():
    adc = AdcChannel(0.0, 10.0, 12)
    assert adc.convert(1.0001) - adc.convert(1.0) in (0.0, pytest.approx(10.0 / 4096))
    assert abs(adc.convert(3.3) - 3.3) <= 10.0 / 4096 / 2


def test_noise_is_reproducible_per_seed():
    a = GapSensorArray(GAP_SLOPES, GAP_OFFSETS, noise_volts=0.01, seed=3).measure([5e-3] * 4)
    b = GapSensorArray(GAP_SLOPES, GAP_OFFSETS, noise_volts=0.01, seed=3).measure([5e-3] * 4)
    c = GapSensorArray(GAP_SLOPES, GAP_OFFSETS, noise_volts=0.01, seed=4).measure([5e-3] * 4)
    assert a == b and a != c


def test_accelerometer_reads_rest_volts_at_rest_and_one_sensitivity_per_g():
    accel = AccelerometerArray(ACCEL_SENSITIVITIES, [2.5] * 4)
    np.testing.assert_allclose(accel.measure([0.0] * 4), [2.5] * 4)
    # 1 g upward (gap closing, negative) raises the output by the sensitivity (eq. 2.5 sign).
    np.testing.assert_allclose(accel.measure([-9.807] * 4), [2.5 + s for s in ACCEL_SENSITIVITIES])


def test_accelerometer_noise_matches_the_datasheet_density():
    accel = AccelerometerArray([1.0], [2.5], noise_density=225e-6, bandwidth_hz=1e4, seed=0)
    samples = np.array([accel.measure([0.0])[0] for _ in range(20000)])
    assert samples.std() == pytest.approx(0.0225, rel=0.03)   # 22.5 mg rms x 1 V/g


def test_nan_input_is_rejected_with_the_field_name():
    with pytest.raises(ValueError, match='accelerometers.accelerations'):
        AccelerometerArray([1.0], [2.5]).measure([float('nan')])
    with pytest.raises(ValueError, match='gap_sensors.gaps'):
        GapSensorArray([1e-3], [0.0]).measure([float('nan')])
