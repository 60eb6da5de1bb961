"""Allocation: the exact inverse (3.41), pass-through (3.3.4) and the inverse force law (3.10)."""

import math

import numpy as np
import pytest

from maglev_common.coordinates import four_corner_geometry
from maglev_controllers.allocation import ExactInverseAllocation, PassThroughAllocation

B, L = 0.1575, 0.2565
KV = [6.0e-4, 7.2e-4, 6.1e-4, 7.8e-4]


def _allocation(**kwargs):
    return ExactInverseAllocation(four_corner_geometry(B, L), KV, **kwargs)


def test_forces_match_the_expanded_eq_3_41():
    fz, mx, my, mt = 950.0, 12.0, -7.0, 3.0
    expected = [(fz + mx / B - my / L + mt / B) / 4, (fz + mx / B + my / L - mt / B) / 4,
                (fz - mx / B + my / L + mt / B) / 4, (fz - mx / B - my / L - mt / B) / 4]
    np.testing.assert_allclose(_allocation().forces([fz, mx, my, mt]), expected, rtol=1e-12)


def test_forces_reproduce_the_efforts_of_eqs_3_35_to_3_38():
    f = _allocation().forces([950.0, 12.0, -7.0, 3.0])
    assert sum(f) == pytest.approx(950.0)
    assert (f[0] + f[1] - f[2] - f[3]) * B == pytest.approx(12.0)
    assert (-f[0] + f[1] + f[2] - f[3]) * L == pytest.approx(-7.0)
    assert (f[0] - f[1] + f[2] - f[3]) * B == pytest.approx(3.0)


def test_inverse_force_law_and_the_5_volt_limit():
    volts = _allocation().volts([4 * 237.8, 0, 0, 0], [5e-3] * 4)
    np.testing.assert_allclose(volts, [5e-3 * np.sqrt(237.8 / kv) for kv in KV])
    assert max(_allocation().volts([4 * 400.0, 0, 0, 0], [7.5e-3] * 4)) == 5.0


def test_negative_force_is_clamped_or_mirrored_as_configured():
    efforts = [0.0, 100.0, 0.0, 0.0]  # pure roll moment: two corners asked to push
    clamped = _allocation().volts(efforts, [5e-3] * 4)
    mirrored = _allocation(negative_force='abs').volts(efforts, [5e-3] * 4)
    assert clamped[2] == 0.0 and clamped[3] == 0.0
    assert mirrored[2] > 0.0


def test_unknown_negative_force_mode_is_rejected():
    with pytest.raises(ValueError, match="allocation.negative_force: 'push' is not one of"):
        _allocation(negative_force='push')


def test_pass_through_sends_each_corner_force_to_its_own_magnet():
    allocation = PassThroughAllocation(KV)
    volts = allocation.volts([240.0, 0.0, -10.0, 100.0], [5e-3, 5e-3, 5e-3, 4e-3])
    assert volts == pytest.approx([5e-3 * math.sqrt(240.0 / KV[0]), 0.0, 0.0, 4e-3 * math.sqrt(100.0 / KV[3])])
