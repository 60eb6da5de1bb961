"""The H2/Hinf controller (5.48): the computed gain rule against the analysis of docs/seeds/001_costa_vehicle.md sec. 8."""

import control
import numpy as np
import pytest

from maglev_common.discrete import DiscreteCascade, DiscreteFilter
from maglev_common.validation import ConfigError
from maglev_controllers.hinf import POLES, ZEROS, HinfController, controller_shape, loop, max_phase_margin_gain
from maglev_controllers.rlq import dof_input_sign


def _stable(gain, inertia):
    return max(p.real for p in control.feedback(loop(gain, inertia)).poles()) < 0


def test_expanded_polynomials_are_those_of_5_48():
    num, den = control.tfdata(controller_shape())
    assert list(num[0][0]) == pytest.approx([1, 223.4, 16194.08, 388412.8, 300480], rel=1e-6)
    assert list(den[0][0]) == pytest.approx([1, 732.4, 262493.38, 2.57708436e7, 7.42259588e8, 0], rel=1e-6)


@pytest.mark.parametrize('dof, inertia, gain', [('heave', 97.0, 1.85e9), ('roll', 5.9156, 1.13e8),
                                                 ('pitch', 7.9287, 1.51e8), ('corner', 24.25, 4.6e8)])
def test_max_phase_margin_gain_and_margins(dof, inertia, gain):
    choice = max_phase_margin_gain(inertia)
    assert choice.gain == pytest.approx(gain, rel=0.01)
    assert choice.phase_margin_deg == pytest.approx(28.7, abs=0.1)
    assert choice.crossover_rad_s == pytest.approx(130.0, rel=0.01)
    assert _stable(choice.gain, inertia)


def test_heave_stability_range_is_the_routh_range():
    """docs/seeds/001_costa_vehicle.md sec. 8: 1.93e7 < K_c < 7.2e9 for heave with M = 97 kg."""
    assert _stable(2.0e7, 97.0) and _stable(7.1e9, 97.0)
    assert not _stable(1.8e7, 97.0) and not _stable(7.4e9, 97.0)


def _discrete_response(controller_sections, w, rate):
    z = np.exp(1j * w / rate)
    return np.prod([np.polyval(s.b, z) / np.polyval(s.a, z) for s in controller_sections])


@pytest.mark.parametrize('rate', [1000.0, 5000.0])
def test_tustin_sections_follow_the_continuous_controller(rate):
    """The bilinear map warps frequency by (2/T) tan(wT/2): below 130 rad/s (the crossover) < 0.1 %."""
    sections = DiscreteCascade.from_zpk(ZEROS, POLES, 1.0, rate).sections
    for w in (0.05, 1.0, 10.0, 130.0):
        ratio = _discrete_response(sections, w, rate) / controller_shape()(1j * w)
        assert abs(ratio) == pytest.approx(1.0, abs=1e-3) and abs(np.angle(ratio, deg=True)) < 0.1
    assert max(abs(p) for s in sections for p in np.roots(s.a)) < 1.0 + 1e-12   # the integrator stays on |z| = 1


def test_one_polynomial_at_5_khz_loses_the_integrator_to_rounding():
    """Why the controller runs in sections: the 5th-order polynomial's roots are lost to rounding.  The
    integrator's root leaves z = 1 by ~1e-9 (outside or inside the circle, with the machine's
    floating-point library: an integrator that leaks, or one that diverges), against ~1e-16 in sections
    (test above)."""
    single = DiscreteFilter.from_continuous(controller_shape(), 5000.0)
    integrator = min(np.roots(single.a), key=lambda p: abs(p - 1.0))
    assert abs(integrator - 1.0) > 1e-10


def test_controller_starts_in_equilibrium_and_pushes_back():
    heave = HinfController(max_phase_margin_gain(97.6).gain, dof_input_sign('heave'), 1000.0, 957.2)
    assert [heave.update(0.0) for _ in range(5)] == pytest.approx([957.2] * 5, rel=1e-12)
    # Gap 1 mm too wide (error ref - z < 0): more lift.
    assert heave.update(-1e-3) > 957.2
    roll = HinfController(max_phase_margin_gain(5.9156).gain, dof_input_sign('roll'), 1000.0)
    assert roll.update(-1e-3) < 0.0   # roll above its reference: a negative moment


def test_gain_must_be_positive():
    with pytest.raises(ConfigError, match='controller.gain'):
        HinfController(-1.0, 1.0, 1000.0)
