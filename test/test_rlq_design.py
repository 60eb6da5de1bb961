"""The RLQ gains come out of python-control's lqr on the seed's models and weights."""

import numpy as np
import pytest

from maglev_bringup.scenario import compile_scenario
from maglev_controllers.config import build_rlq
from maglev_controllers.rlq import auxiliary_zero_weights, design_rlq, dof_input_sign

# Printed gains, seed 001 eqs. 5.28, 5.35, 5.39, 5.43 and 5.47 (two decimals printed).
PRINTED_GAINS = {
    'heave': (57919.19, -3389.66, 439247.06),
    'roll': (-3555.04, 206.79, -27092.49),
    'pitch': (-4875.37, 280.45, -37484.55),
    'torsion': (-6654.96, 283.79, -67882.25),
}


def _shipped_designs(scenario):
    """``{dof: RlqDesign}`` of the RLQ nodes of a shipped scenario, as its nodes design them."""
    plan = compile_scenario(f'config/scenarios/{scenario}.yaml')
    return {n.dof: build_rlq(n.parameters).design for n in plan.controller_nodes()}


def test_the_shipped_non_rigid_set_designs_the_printed_gains():
    designs = _shipped_designs('costa_sensor_offset')     # controller set costa_rlq_nonrigid
    assert set(designs) == set(PRINTED_GAINS)
    for dof, gains in PRINTED_GAINS.items():
        np.testing.assert_allclose(designs[dof].gains, gains, atol=0.006, err_msg=dof)


def test_the_shipped_siso_set_designs_the_printed_corner_gains_on_a_quarter_of_97_6_kg():
    designs = _shipped_designs('costa_sensor_offset_siso')
    assert set(designs) == {'gap_1', 'gap_2', 'gap_3', 'gap_4'}
    for design in designs.values():
        np.testing.assert_allclose(design.gains, (15260.04, -870.63, 118093.44), atol=0.006)   # eq. 5.47
    np.testing.assert_allclose(design_rlq(97.6 / 4, dof_input_sign('gap_1'), -32.0, 13300.0).gains,
                               designs['gap_1'].gains)


def test_printed_heave_gains_need_97_6_kg_not_the_texts_97_kg():
    """Erratum 1: with M = 97 kg, K1 and K2 differ from the printed ones."""
    design = design_rlq(97.0, -1.0, -32.0, 184000.0)
    assert abs(design.gains[0] - 57919.19) > 50.0
    np.testing.assert_allclose(design.gains, (57819.53, -3376.54, 439247.06), atol=0.01)


def test_pitch_poles_are_those_of_I_yy_not_the_printed_ones():
    """Erratum 2: the printed pitch poles (-11.42 +- 15.81j, -16.66) come from I_xx."""
    pitch = design_rlq(7.9287, 1.0, -32.0, 1340.0)
    poles = sorted(pitch.closed_loop_poles, key=lambda p: (p.real, p.imag))
    np.testing.assert_allclose(poles, sorted([-15.38, -10.00 - 14.41j, -10.00 + 14.41j],
                                             key=lambda p: (p.real, p.imag)), atol=0.01)
    with_ixx = design_rlq(5.9156, 1.0, -32.0, 1340.0)
    assert min(p.real for p in with_ixx.closed_loop_poles) == pytest.approx(-16.66, abs=0.01)


def test_weights_place_the_double_auxiliary_zero():
    q = auxiliary_zero_weights(-32.0)
    np.testing.assert_allclose(q, [[4096, -64, 65536], [-64, 1, -1024], [65536, -1024, 1048576]])


def test_positive_auxiliary_zero_is_rejected_with_its_range():
    with pytest.raises(ValueError, match=r'controller.auxiliary_zero: 5 is outside the allowed range'):
        auxiliary_zero_weights(5.0)
