"""The rigid-body min-max allocation (sec. 3.3.2) against a linear program."""

import numpy as np
import pytest
from scipy.optimize import linprog

from maglev_controllers.allocation import admissible_rigid_efforts, min_max_forces

B, L = 0.1575, 0.2565


def _lp_min_max(fz, mx, my):
    # variables F1..F4, Fu: minimise Fu subject to the three equalities and 0 <= F_i <= Fu
    c = [0, 0, 0, 0, 1]
    a_eq = [[1, 1, 1, 1, 0], [B, B, -B, -B, 0], [-L, L, L, -L, 0]]
    a_ub = [[1 if j == i else 0 for j in range(4)] + [-1] for i in range(4)]
    result = linprog(c, A_ub=a_ub, b_ub=[0] * 4, A_eq=a_eq, b_eq=[fz, mx, my], bounds=[(0, None)] * 5)
    assert result.success
    return result.x[4]


def test_pure_heave_is_shared_equally():
    assert min_max_forces(957.0, 0.0, 0.0, B, L) == pytest.approx([957.0 / 4] * 4)


@pytest.mark.parametrize('seed', range(20))
def test_min_max_matches_the_linear_program(seed):
    rng = np.random.default_rng(seed)
    fz = rng.uniform(100.0, 1500.0)
    mx, my = rng.uniform(-1, 1) * fz * B, rng.uniform(-1, 1) * fz * L
    forces = min_max_forces(fz, mx, my, B, L)
    assert min(forces) >= -1e-9
    assert sum(forces) == pytest.approx(fz)
    assert (forces[0] + forces[1] - forces[2] - forces[3]) * B == pytest.approx(mx)
    assert (-forces[0] + forces[1] + forces[2] - forces[3]) * L == pytest.approx(my)
    assert max(forces) == pytest.approx(_lp_min_max(fz, mx, my), rel=1e-7)


def test_inadmissible_requests_are_brought_into_the_admissible_band():
    assert admissible_rigid_efforts(-5.0, 1.0, 1.0, B, L) == (0.0, 0.0, 0.0)
    fz, mx, my = admissible_rigid_efforts(100.0, 50.0, -80.0, B, L)
    assert (fz, mx, my) == (100.0, pytest.approx(100.0 * B), pytest.approx(-100.0 * L))
    assert min(min_max_forces(fz, mx, my, B, L)) >= -1e-9
