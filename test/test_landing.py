"""The landing figures of a device log after a fault (maglev_bringup.analysis.landing), on logs built by hand."""

import numpy as np
import pytest

from maglev_bringup.analysis.landing import landing

STOPS = (0.5e-3, 7.5e-3)     # the vehicle's rail and pads


def _log(gaps, volts, rate=250.0):
    n = len(gaps)
    gaps = np.asarray(gaps, dtype=float).reshape(n, -1)
    at_stop = (gaps <= STOPS[0]) | (gaps >= STOPS[1])
    return {'wall_s': list(100.0 + np.arange(n) / rate), 'time_s': list(np.arange(n) / rate),
            'volts': np.asarray(volts, dtype=float).reshape(n, -1).tolist(), 'magnet_gaps': gaps.tolist(),
            'at_stop': at_stop.tolist()}


def test_a_fall_onto_the_pads_gives_the_safe_time_the_lowest_gap_and_the_touchdown_speed():
    # levitating at 5 mm on 3 V; the fault at tick 10; the command held 5 ticks, then 0 V; the gap
    # opens at 0.1 m/s (0.4 mm a tick) from tick 20 and reaches the pads (7.5 mm) at tick 26.
    gaps = [5e-3] * 20 + [5e-3 + 0.4e-3 * k for k in range(1, 6)] + [7.5e-3] * 11
    volts = [3.0] * 15 + [0.0] * 21
    figures = landing(_log(gaps, volts), 100.0 + 10 / 250.0, STOPS, [0.0])
    assert figures.safe_after_periods == 5 and figures.safe_after_s == pytest.approx(5 / 250.0)
    assert figures.levitating_before
    assert figures.lowest_gap == pytest.approx(5e-3) and not figures.reached_rail
    assert figures.landed and figures.touchdown_speed == pytest.approx(0.5e-3 * 250)   # 7.0 -> 7.5 mm


def test_a_magnet_on_its_rail_and_a_command_never_safe_are_reported():
    gaps = [5e-3] * 5 + [3e-3, 1e-3, 0.5e-3, 0.5e-3]
    figures = landing(_log(gaps, [3.0] * 5 + [4.0] * 4), 100.0 + 2 / 250.0, STOPS, [0.0])
    assert figures.reached_rail and figures.lowest_gap == pytest.approx(0.5e-3)
    assert figures.safe_after_periods is None and figures.safe_after_s is None
    assert not figures.landed and figures.touchdown_speed is None
    late = landing(_log(gaps, [3.0] * 9), 100.0 + 8 / 250.0, STOPS, [0.0])
    assert not late.levitating_before        # on the rail already when the fault came


def test_every_magnet_counts_the_fastest_touchdown_wins():
    a = [5e-3] * 4 + [6e-3, 7e-3, 7.5e-3, 7.5e-3]           # 0.5 mm in the tick onto the pads: 0.125 m/s
    b = [5e-3] * 4 + [5.5e-3, 6e-3, 6.5e-3, 7.5e-3]         # 1 mm: 0.25 m/s
    figures = landing(_log(np.column_stack([a, b]), np.zeros((8, 2))), 100.0, STOPS, [0.0, 0.0])
    assert figures.touchdown_speed == pytest.approx(0.25) and figures.landed and figures.safe_after_periods == 0
    assert not figures.levitating_before     # nothing before the fault: the log starts with it


def test_a_fault_after_the_log_is_refused():
    with pytest.raises(ValueError, match='after the log'):
        landing(_log([5e-3] * 3, [3.0] * 3), 200.0, STOPS, [0.0])


def test_a_fault_never_injected_or_a_log_without_ticks_is_refused_by_name():
    with pytest.raises(ValueError, match='never injected'):
        landing(_log([5e-3] * 3, [3.0] * 3), None, STOPS, [0.0])
    with pytest.raises(ValueError, match='no ticks'):
        landing({}, 100.0, STOPS, [0.0])
