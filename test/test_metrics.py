"""Metric functions against analytic responses."""

import control
import numpy as np
import pytest

from maglev_bringup.analysis.metrics import disturbance_metrics, rms_deviation, step_metrics


def test_step_metrics_of_a_known_second_order_system():
    zeta, wn = 0.3, 20.0
    t = np.arange(0.0, 3.0, 1e-4)
    system = control.tf([wn ** 2], [1, 2 * zeta * wn, wn ** 2])
    y = control.step_response(system, t).outputs
    # Shift to a 7.5 -> 5.0 mm step at 1 s, as the heave scenario.
    time = np.concatenate([np.arange(0.0, 1.0, 1e-4), 1.0 + t])
    signal = np.concatenate([np.full(10000, 7.5e-3), 7.5e-3 - 2.5e-3 * y])
    m = step_metrics(time, signal, 1.0, 4.0, 7.5e-3, 5.0e-3)
    wd = wn * np.sqrt(1 - zeta ** 2)
    assert m['overshoot_pct'] == pytest.approx(100 * np.exp(-np.pi * zeta / np.sqrt(1 - zeta ** 2)), abs=0.05)
    # 0-100 % rise time of an underdamped second-order system: (pi - acos(zeta)) / wd.
    assert m['rise_time_s'] == pytest.approx((np.pi - np.arccos(zeta)) / wd, abs=2e-4)
    # Exact response 1 - exp(-zeta wn t) sin(wd t + acos zeta) / sqrt(1 - zeta^2): last exit of the 2 % band.
    fine = np.arange(0.0, 3.0, 1e-6)
    exact = 1 - np.exp(-zeta * wn * fine) * np.sin(wd * fine + np.arccos(zeta)) / np.sqrt(1 - zeta ** 2)
    reference = fine[np.nonzero(np.abs(exact - 1) >= 0.02)[0][-1] + 1]
    assert m['settling_time_s'] == pytest.approx(reference, abs=2e-4)
    assert m['settling_time_s'] == pytest.approx(4.0 / (zeta * wn), rel=0.2)  # envelope estimate


def test_disturbance_peak_and_settling_of_a_decaying_exponential():
    t = np.arange(0.0, 2.0, 1e-3)
    signal = np.where(t >= 1.0, 2e-3 * np.exp(-(t - 1.0) / 0.1), 0.0)
    m = disturbance_metrics(t, signal, np.zeros_like(t), 1.0)
    assert m['peak_deviation'] == pytest.approx(2e-3)
    assert m['settling_time_s'] == pytest.approx(0.1 * np.log(50), abs=2e-3)


def test_rms_uses_the_table_6_1_sampling():
    t = np.arange(0.0, 10.0, 2e-4)
    signal = np.where(t >= 2.0, 1.0, 0.0) * np.sin(2 * np.pi * 3.0 * t)
    value, used = rms_deviation(t, signal, np.zeros_like(t), 2.0, 8.2e-3, 500)
    assert used == 500
    assert value == pytest.approx(1 / np.sqrt(2), rel=0.02)
    _, used_short = rms_deviation(t[t <= 6.0], signal[t <= 6.0], np.zeros(np.sum(t <= 6.0)), 2.0)
    assert used_short == 488


def test_metrics_of_a_run_that_ended_early_are_nan_not_a_crash():
    t = np.arange(0.0, 1.0, 1e-3)
    y = np.zeros_like(t)
    m = step_metrics(t, y, 2.0, 3.0, 7.5e-3, 5e-3)
    assert all(np.isnan(v) for v in m.values())
    assert np.isnan(disturbance_metrics(t, y, y, 2.0)['peak_deviation'])
    assert rms_deviation(t, y, y, 2.0) == (pytest.approx(float('nan'), nan_ok=True), 0)


def test_a_step_that_never_reaches_its_reference_has_no_rise_time():
    time = np.linspace(0.0, 1.0, 1001)
    response = 0.9 * (1.0 - np.exp(-time / 0.05))
    info = step_metrics(time, response, 0.0, 1.0, 0.0, 1.0)
    assert np.isnan(info['rise_time_s']) and info['overshoot_pct'] == 0.0
    assert np.isnan(info['settling_time_s'])   # never inside the 2 % band of the reference
