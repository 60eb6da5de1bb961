"""The RLQ gains come out of python-control's lqr on the seed's models and weights."""

import numpy as np
import pytest
import yaml

from maglev_bringup.compile.scenario import compile_scenario
from maglev_common.validation import ConfigError
from maglev_controllers.config import build_rlq, hand_over_rlq
from maglev_controllers.rlq import (RlqController, auxiliary_zero_weights, delayed_loop_poles, design_rlq,
                                    design_rlq_next_tick, dof_input_sign)

# Printed gains, seed 001 eqs. 5.28, 5.35, 5.39, 5.43 and 5.47 (two decimals printed).
PRINTED_GAINS = {
    'heave': (57919.19, -3389.66, 439247.06),
    'roll': (-3555.04, 206.79, -27092.49),
    'pitch': (-4875.37, 280.45, -37484.55),
    'torsion': (-6654.96, 283.79, -67882.25),
}


def _shipped_designs(scenario, actuation='on_arrival', rate=None):
    """``{dof: RlqDesign}`` of the RLQ nodes of a shipped scenario, as its nodes design them.  The seed
    printed the continuous design (a command that acts at once: ``actuation: on_arrival``)."""
    overrides = [('actuation', actuation)] + ([('control_rate_hz', rate)] if rate else [])
    plan = compile_scenario(f'config/scenarios/{scenario}.yaml', overrides)
    return {n.dof: build_rlq(n.parameters).design for n in plan.controller_nodes()}


def test_the_next_tick_design_tends_to_the_printed_gains_as_the_period_shrinks():
    """dlqr on the delay-augmented model with the sampled cost: at the seed's 5 kHz K1..K3 are within
    0.5 % of the printed gains (torsion's K3, the fastest loop, 0.48 %); at 250 Hz the one-period delay
    takes up to 10 % off them."""
    for rate, tolerance in ((5000.0, 0.005), (250.0, 0.10)):
        designs = _shipped_designs('costa_sensor_offset', 'next_tick', rate)
        for dof, printed in PRINTED_GAINS.items():
            gains = designs[dof].gains
            assert len(gains) == 4 and designs[dof].period_s == pytest.approx(1.0 / rate)
            np.testing.assert_allclose(gains[:3], printed, rtol=tolerance, err_msg=f'{dof} at {rate:g} Hz')
            assert max(abs(p) for p in designs[dof].closed_loop_poles) < 1.0
    fast = design_rlq_next_tick(97.6, -1.0, -32.0, 184000.0, 1.0 / 5000.0)
    slow = design_rlq_next_tick(97.6, -1.0, -32.0, 184000.0, 1.0 / 250.0)
    assert abs(slow.gains[0] / PRINTED_GAINS['heave'][0] - 1.0) > 0.01 > abs(fast.gains[0] / PRINTED_GAINS['heave'][0] - 1.0)
    assert 0.0 < fast.gains[3] < slow.gains[3] < 0.5


def test_the_next_tick_design_places_its_own_delayed_loop_poles():
    """The poles dlqr returns are those of the law on the delay-augmented model (an independent
    eigenvalue computation), and the continuous gains run one period late lose stability sooner."""
    design = design_rlq_next_tick(97.6, -1.0, -32.0, 184000.0, 1.0 / 250.0)
    np.testing.assert_allclose(sorted(delayed_loop_poles(design.gains, 97.6, -1.0, 1.0 / 250.0), key=lambda p: (p.real, p.imag)),
                               sorted(design.closed_loop_poles, key=lambda p: (p.real, p.imag)), atol=1e-9)
    printed = PRINTED_GAINS['heave']
    assert max(abs(p) for p in delayed_loop_poles(printed, 97.6, -1.0, 1.0 / 250.0)) < 1.0
    assert max(abs(p) for p in delayed_loop_poles(printed, 97.6, -1.0, 1.0 / 40.0)) > 1.0


def test_a_next_tick_design_unstable_at_the_scenario_rate_is_refused_naming_rate_and_poles():
    with pytest.raises(ConfigError, match=r'rlq_node.actuation: next_tick at 40 Hz: the heave loop with the '
                                          r'one-period delay is unstable \(z-plane poles .*j'):
        build_rlq(dict(_shipped_node_values(), design='explicit', gains=[57919.19, -3389.66, 439247.06, 0.0],
                       control_rate_hz=40.0))


def _shipped_node_values():
    plan = compile_scenario('config/scenarios/costa_sensor_offset.yaml')
    return dict(next(n for n in plan.controller_nodes() if n.dof == 'heave').parameters)


def _poles(design):
    return sorted(design.closed_loop_poles, key=lambda p: (p.real, p.imag))


@pytest.mark.parametrize('actuation', ['next_tick', 'on_arrival'])
def test_a_design_handed_over_by_the_runner_runs_the_same_law_bit_for_bit(actuation):
    """The runner's lqr gains, through a params file (YAML doubles read back exactly), build the law the
    node would design, and the node's own eigenvalues of the loop give the designed poles."""
    values = dict(_shipped_node_values(), actuation=actuation)
    designed = build_rlq(values)
    handed = yaml.safe_load(yaml.safe_dump(hand_over_rlq(values)))
    assert handed['design'] == 'handed_over' and handed['gains'] == list(designed.design.gains)
    built = build_rlq(handed)
    assert built.design.handed_over and not designed.design.handed_over
    assert built.law.gains == designed.law.gains and built.design.period_s == designed.design.period_s
    np.testing.assert_allclose(_poles(built.design), _poles(designed.design), rtol=1e-9, atol=1e-12)
    inputs = [(1e-4 * np.sin(k / 7.0), 1e-3 * np.cos(k / 5.0)) for k in range(200)]
    assert [built.law.update(*i) for i in inputs] == [designed.law.update(*i) for i in inputs]
    assert hand_over_rlq(handed) == handed


def test_handed_over_gains_are_checked_as_explicit_ones_are():
    handed = hand_over_rlq(_shipped_node_values())
    with pytest.raises(ConfigError, match=r'rlq_node.gains: has 3 elements; design: handed_over with actuation: '
                                          r'next_tick needs 4 \(K1..K4\)'):
        build_rlq(dict(handed, gains=handed['gains'][:3]))
    with pytest.raises(ConfigError, match=r'rlq_node.actuation: next_tick at 40 Hz: the heave loop with the '
                                          r'one-period delay is unstable'):
        build_rlq(dict(handed, control_rate_hz=40.0, gains_designed_for=handed['gains_designed_for'][:3] + [40.0]))


def test_handed_over_gains_for_other_values_than_the_nodes_are_refused_naming_both():
    """A run's params file edited by hand (a new inertia) must not run the old gains."""
    handed = hand_over_rlq(_shipped_node_values())
    with pytest.raises(ConfigError, match=r'rlq_node.gains_designed_for: the handed-over gains were designed for '
                                          r'\[inertia, auxiliary_zero, inverse_rho, control_rate_hz\] = '
                                          r'\[97.6, -32.0, 184000.0, 1000.0\], this node has \[90.0, -32.0'):
        build_rlq(dict(handed, inertia=90.0))
    with pytest.raises(ConfigError, match=r'rlq_node.gains_designed_for: is only used with design: handed_over'):
        build_rlq(dict(_shipped_node_values(), gains_designed_for=[97.6, -32.0, 184000.0, 1000.0]))


def test_the_next_tick_law_starts_in_equilibrium_and_holds_it():
    """Preloaded with the hover effort, zero error and rate give that effort every sample (the integral
    preloaded with -(1 + K4) u0, the previous effort with u0)."""
    design = design_rlq_next_tick(97.6, -1.0, -32.0, 184000.0, 1.0 / 1000.0)
    law = RlqController(design.gains, 1000.0, initial_effort=957.2)
    assert [law.update(0.0, 0.0) for _ in range(5)] == pytest.approx([957.2] * 5, rel=1e-12)
    assert law.update(-1e-3, 0.0) > 957.2      # the gap 1 mm too wide: more lift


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
