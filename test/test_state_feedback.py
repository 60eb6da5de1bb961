"""Seed 002: the state-feedback and observer design computed by pole placement, and its erratum."""

import control
import numpy as np
import pytest

from maglev_common.validation import ConfigError
from maglev_controllers.state_feedback import (ObserverStateFeedback, ball_linear_model, closed_loop_poles,
                                               conjugate_poles, design_state_feedback, design_state_feedback_next_tick,
                                               next_tick_loop_poles)

BALL = dict(mass=0.04, force_constant=1e-4, resistance=1.2, inductance=0.01, gap=0.012, gravity=9.81)
POLES = [0.9199 + 0.0774j, 0.9199 - 0.0774j, 0.0, 0.0]
OBSERVER = [0.46 + 0.0387j, 0.46 - 0.0387j, 0.0]


def _design(linearisation):
    a, b, c, _ = ball_linear_model(**BALL, linearisation=linearisation)
    return design_state_feedback(a, b, c, 0.01, POLES, OBSERVER)


def test_printed_linearisation_reproduces_the_published_model_and_gains():
    design = _design('printed')
    g15 = [[1.0404, 0.0098, -0.0009], [8.0057, 0.9468, -0.1480], [2.9324, 0.5920, 0.2383]]
    assert np.round(design.G, 4).tolist() == g15                          # eq. 15
    assert np.round(design.H.ravel(), 4).tolist() == [-0.0003, -0.0897, 0.5567]
    # Published f_a, F (22-23) and L (24), computed from the 4-decimal G, H: within 0.1 %.
    assert design.F == pytest.approx([-191.0138, -7.0467, 1.2416], rel=1e-3)
    assert design.f_a == pytest.approx(-8.2877, rel=1e-3)
    assert design.L == pytest.approx([1.3056, 32.0409, 26.6330], rel=1e-3)


def test_equilibrium_current_and_the_factor_2_erratum():
    a_printed, _, _, i0 = ball_linear_model(**BALL, linearisation='printed')
    a_exact, *_ = ball_linear_model(**BALL, linearisation='exact')
    assert i0 == pytest.approx(0.7517, abs=1e-4)                           # eq. 12
    assert a_printed[1, 0] == pytest.approx(9.81 / 0.012) and a_exact[1, 0] == pytest.approx(2 * 9.81 / 0.012)
    # The derivative of eq. 10 itself, by finite differences, has the factor 2.
    k, m, x0 = 1e-4, 0.04, 0.012
    dx = 1e-9
    accel = lambda x: 9.81 - k / m * (i0 / x) ** 2   # noqa: E731
    assert (accel(x0 + dx) - accel(x0 - dx)) / (2 * dx) == pytest.approx(a_exact[1, 0], rel=1e-6)


def test_the_published_design_is_unstable_on_the_correct_model_and_the_redesign_is_not():
    published, redesign = _design('printed'), _design('exact')
    a, b, c, _ = ball_linear_model(**BALL, linearisation='exact')
    exact = control.c2d(control.ss(a, b, c, 0.0), 0.01, 'zoh')
    # On its own model the published loop has the placed poles (separation principle) ...
    own = closed_loop_poles(published, published.G, published.H)
    assert max(abs(own)) == pytest.approx(abs(POLES[0]), abs=1e-3)
    # ... on the correct linearisation its dominant poles leave the unit circle (docs/seeds/002_mota_ball.md: 1.0652 +- 0.061j).
    wrong = closed_loop_poles(published, np.asarray(exact.A), np.asarray(exact.B))
    assert max(abs(wrong)) == pytest.approx(abs(1.0652 + 0.061j), abs=2e-3)
    assert redesign.F == pytest.approx([-268.144, -7.4552, 1.2651], rel=1e-4)
    assert redesign.f_a == pytest.approx(-8.2328, rel=1e-4)
    right = closed_loop_poles(redesign, np.asarray(exact.A), np.asarray(exact.B))
    assert max(abs(right)) == pytest.approx(abs(POLES[0]), abs=1e-3)


def _sorted(poles):
    return sorted((complex(p) for p in poles), key=lambda p: (round(p.real, 6), p.imag))


def test_the_next_tick_design_places_the_seed_poles_and_one_for_the_delay():
    """On the delay-augmented model the loop (state [x, p, xhat, x_a]) has the seed's four tracking poles,
    one more at 0 for the delay and the observer's three (separation); the published gains, redesigned for
    the delay on the printed model, still leave the unit circle on the correct one."""
    a, b, c, _ = ball_linear_model(**BALL, linearisation='exact')
    design = design_state_feedback_next_tick(a, b, c, 0.01, POLES, OBSERVER)
    assert design.next_tick and len(design.F) == 4
    expected = _sorted(POLES + [0.0] + OBSERVER)
    np.testing.assert_allclose(_sorted(design.closed_loop_poles), expected, atol=2e-3)   # repeated poles at 0
    a_p, b_p, c_p, _ = ball_linear_model(**BALL, linearisation='printed')
    published = design_state_feedback_next_tick(a_p, b_p, c_p, 0.01, POLES, OBSERVER)
    assert max(abs(next_tick_loop_poles(published, design.G, design.H))) > 1.0


def test_the_next_tick_law_starts_in_equilibrium_and_pushes_back():
    a, b, c, i0 = ball_linear_model(**BALL, linearisation='exact')
    design = design_state_feedback_next_tick(a, b, c, 0.01, POLES, OBSERVER)
    law = ObserverStateFeedback(design, 0.012, 1.2 * i0, 0.0, 12.0)
    assert [law.step(0.012, 0.012) for _ in range(5)] == pytest.approx([1.2 * i0] * 5, rel=1e-12)
    assert law.step(0.012, 0.0125) > 1.2 * i0          # the ball 0.5 mm too low (gap wider): more current


def test_poles_must_come_in_conjugate_pairs_inside_the_unit_circle():
    with pytest.raises(ConfigError, match='no conjugate'):
        conjugate_poles([0.9, 0.9], [0.1, 0.2], 'poles')
    with pytest.raises(ConfigError, match='not inside the unit circle'):
        conjugate_poles([1.2], [0.0], 'poles')
