"""The H2/Hinf controller (5.48): the computed gain rule against the notes' analysis (sec. 6.4)."""

import control
import pytest

from maglev_controllers.hinf import controller_shape, loop, max_phase_margin_gain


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


def test_heave_stability_range_of_the_notes():
    """Notes sec. 6.4: 1.93e7 < K_c < 7.2e9 for heave with M = 97 kg."""
    assert _stable(2.0e7, 97.0) and _stable(7.1e9, 97.0)
    assert not _stable(1.8e7, 97.0) and not _stable(7.4e9, 97.0)
