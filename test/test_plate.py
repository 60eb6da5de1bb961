"""Seed 003, the triangular plate: geometry, the point lead, its failure with three points, the decoupled fix."""

import math

import control
import numpy as np
import pytest

from maglev_bringup.analysis.metrics import compute_metrics
from maglev_bringup.compile.scenario import compile_scenario
from maglev_bringup.simulate.closed_loop import ClosedLoop
from maglev_common.parameters import resolve
from maglev_common.validation import ConfigError
from maglev_controllers.allocation import DirectVoltage
from maglev_controllers.config import ALLOCATION_PARAMETERS, LEAD_PARAMETERS, build_allocation, build_lead
from maglev_controllers.lead import (continuous_stability_bound, design_modal_lead, lead_shape, point_loop_poles,
                                     sampled_point_loop)
from maglev_plant.config import PLATE_PLANT_PARAMETERS, build_plate_plant
from maglev_plant.plate import lamina_inertia, modal_masses, point_geometry, point_mass_matrix

R, M, SIDE = 0.15, 0.075, 0.3
GEOMETRY = point_geometry(R, [90.0, 210.0, 330.0])
INERTIAS = lamina_inertia(M, SIDE)


def _spectral_radius(loop):
    return max(abs(control.poles(loop)))


def _run(scenario, plant=None, gain=None):
    plan = compile_scenario(f'config/scenarios/{scenario}.yaml')
    plan.node('plant_node').parameters.update(plant or {})
    if gain is not None:
        for node in plan.controller_nodes():
            node.parameters['gain'] = gain
    arrays = ClosedLoop(plan).run().arrays()
    return arrays, compute_metrics(arrays, plan)


def test_point_geometry_is_t_and_its_inverse():
    """Notes sec. 4.7: g = T q with rows [1, Y, -X]; z = mean gap, phi = (2 g1 - g2 - g3)/(3 r), theta = (g2 - g3)/(sqrt(3) r)."""
    t = np.array([[1, R, 0], [1, -R / 2, R * math.sqrt(3) / 2], [1, -R / 2, -R * math.sqrt(3) / 2]])
    assert np.allclose(GEOMETRY, t, atol=1e-15)
    g = np.array([0.018, 0.019, 0.0185])
    z, phi, theta = np.linalg.solve(t, g)
    assert z == pytest.approx(g.mean())
    assert phi == pytest.approx((2 * g[0] - g[1] - g[2]) / (3 * R))
    assert theta == pytest.approx((g[1] - g[2]) / (math.sqrt(3) * R))
    with pytest.raises(ConfigError, match='point_angles_deg.*collinear'):
        point_geometry(R, [0.0, 180.0, 360.0])


def test_point_mass_matrix_couples_the_points():
    inertia = INERTIAS[0]
    assert inertia == pytest.approx(M * SIDE ** 2 / 24)
    mass = point_mass_matrix(GEOMETRY, M, INERTIAS)
    assert mass[0, 0] == pytest.approx(M / 9 + 4 * inertia / (9 * R ** 2))
    assert mass[0, 1] == pytest.approx(M / 9 - 2 * inertia / (9 * R ** 2))
    assert mass[0, 1] / mass[0, 0] == pytest.approx(0.40, abs=0.005)          # "about 40 % coupling"
    inradius = point_geometry(SIDE / math.sqrt(12), [90.0, 210.0, 330.0])
    assert np.allclose(point_mass_matrix(inradius, M, INERTIAS) - np.diag([M / 3] * 3), 0.0, atol=1e-12)
    tilt, _, heave = modal_masses(GEOMETRY, M, INERTIAS)
    assert heave == pytest.approx(M / 3) and tilt == pytest.approx(2 * inertia / (3 * R ** 2))
    assert tilt == pytest.approx(heave / 3)      # the tilt modes see a third of the seed's 25 g


def test_the_lead_is_the_seeds_design():
    # Tustin of (s + 49)/(s + 149) at h = 1 ms: eq. 6.11's C1, C2 and the factor the seed drops.
    h = 1e-3
    lead = control.sample_system(lead_shape(49.0, 149.0), h, method='tustin')
    num, den = (np.ravel(x) for x in control.tfdata(lead))
    assert num[0] / den[0] == pytest.approx((2 + 49 * h) / (2 + 149 * h), abs=1e-5)     # 0.95347
    assert num[1] / num[0] == pytest.approx((49 * h - 2) / (2 + 49 * h), abs=1e-6)      # C1 = -0.952172
    assert den[1] / den[0] == pytest.approx((149 * h - 2) / (2 + 149 * h), abs=1e-6)    # C2 = -0.861331
    # Routh (eq. 6.7): K < -314.7 (-314.57 without the seed's exact pole-zero cancellation).
    assert continuous_stability_bound() == pytest.approx(-314.7, abs=0.15)
    # The continuous double pole at -50 near K = -422.5 (docs/seeds/003_dasilva_plate.md sec. 4) ...
    poles = point_loop_poles(-422.5)
    assert max(abs(p.imag) for p in poles) < 5.0 and all(abs(p.real + 50) < 4 for p in poles[1:])
    # ... and, sampled at 1 kHz on the seed's model (m = 25 g, k_x = 60 N/m, k_i = 0.58 N/A), stability
    # from K = -314.6 and complex poles from K ~ -410 near z = 0.957 (docs/seeds/003_dasilva_plate.md sec. 4, the check of Fig. 6.3).
    def radius(k):
        return _spectral_radius(sampled_point_loop(0.025, 60.0, 0.58, k, 1000.0))
    assert radius(-313.0) > 1.0 > radius(-316.0)
    complex_at = [k for k in np.arange(-400.0, -420.0, -1.0)
                  if np.max(np.abs(control.poles(sampled_point_loop(0.025, 60.0, 0.58, k, 1000.0)).imag)) > 1e-6]
    assert complex_at and complex_at[0] == pytest.approx(-410.0, abs=5.0)


def test_modal_design_places_the_seeds_poles_on_each_coordinate():
    seed_poles = point_loop_poles(-370.0)
    for inertia, sign in ((M, -1.0), (INERTIAS[0], 1.0)):
        design = design_modal_lead(inertia, seed_poles, sign)
        # The coordinate behind the exact allocation: I q'' = sign u.
        loop = control.feedback(sign * design.gain * lead_shape(design.zero, design.pole)
                                * control.tf([1.0], [inertia, 0.0, 0.0]))
        assert np.sort_complex(control.poles(loop)) == pytest.approx(np.sort_complex(seed_poles), abs=1e-6)
        assert control.dcgain(loop) == pytest.approx(1.0)                       # two integrators
    with pytest.raises(ConfigError, match='closed_loop_poles'):
        design_modal_lead(M, [-10.0, 5.0, -3.0], -1.0)


def _rig_linearisation():
    """k_x, k_i of F = k i^2/g^2 at x0 = 18.5 mm carrying a third of the plate's weight."""
    values = resolve(PLATE_PLANT_PARAMETERS, {}, 'plant_node')
    weight = values['mass'] * values['gravity'] / 3
    current = 0.0185 * math.sqrt(weight / values['force_constant'])
    return 2 * weight / 0.0185, 2 * weight / current


def test_linear_analysis_one_point_holds_three_points_diverge_only_with_a_slow_driver_and_a_high_gain():
    """Why the seed's three loops failed: three identical point loops decouple into the plate's modes;
    the tilt modes see a third of the mass, so the same lead has three times the loop gain there.
    In continuous time that does not matter (the Routh bound does not depend on the mass); sampled,
    behind a driver lag, at a high gain, it does."""
    k_x, k_i = _rig_linearisation()
    tilt, _, heave = modal_masses(GEOMETRY, M, INERTIAS)
    alone = point_mass_matrix(GEOMETRY, M, INERTIAS)[0, 0]

    def radius(mass, gain, tau):
        return _spectral_radius(sampled_point_loop(mass, k_x, k_i, gain, 1000.0, tau))
    # The shipped case: K = -1200 A/m, 2 ms driver.
    assert radius(alone, -1200.0, 2e-3) < 0.995 and radius(heave, -1200.0, 2e-3) < 0.99
    assert radius(tilt, -1200.0, 2e-3) > 1.005
    # The seed's own design gain, or an ideal driver, or a 1 ms one: every mode stable.
    for gain, tau in ((-370.0, 2e-3), (-1200.0, 0.0), (-1200.0, 1e-3)):
        assert max(radius(m, gain, tau) for m in (tilt, alone, heave)) < 1.0, (gain, tau)


def test_three_point_leads_lose_the_plate_one_point_alone_levitates():
    """The seed's observation (sec. 7.2), on the nonlinear plant with the sensor models."""
    arrays, metrics = _run('dasilva_plate_three_leads')
    assert not metrics['stable']
    tilt = arrays['true_position'][:, 1:]
    assert np.max(np.abs(tilt[arrays['time'] < 0.5])) < 1e-3            # it levitated before the step ...
    assert np.max(np.abs(tilt)) > 5e-3                                  # ... then the tilt modes ran away
    arrays, metrics = _run('dasilva_plate_one_point')
    assert metrics['stable'], metrics['stability']
    final = arrays['true_sensor_gaps'][-1]
    assert final[0] == pytest.approx(18.74e-3, abs=0.05e-3)             # the lead's offset: no integrator
    assert np.all(final[1:] > 19.98e-3)                                 # the others rest on their supports


@pytest.mark.parametrize('plant, gain', [({}, -370.0 / 0.4), ({'driver_model': 'ideal'}, None)],
                         ids=['seed design gain', 'ideal driver'])
def test_three_point_leads_hold_with_the_seeds_design_gain_or_an_ideal_driver(plant, gain):
    """The rigid coupling alone does not break the three loops (docs/rigs.md)."""
    _, metrics = _run('dasilva_plate_three_leads', plant, gain)
    assert metrics['stable'], metrics['stability']


def test_decoupled_loops_levitate_the_plate_through_steps_and_a_load():
    arrays, metrics = _run('dasilva_plate_decoupled')
    assert metrics['stable'], metrics['stability']
    step = metrics['signals']['heave']['reference_step']
    assert step['overshoot_pct'] == pytest.approx(28.0, abs=3.0)
    assert step['settling_time_s'] == pytest.approx(0.25, abs=0.05)
    assert arrays['true_position'][-1, 1] == pytest.approx(2e-3, abs=0.05e-3)     # the roll step
    assert np.all(arrays['coil_volts'] > 2.0) and np.all(arrays['coil_volts'] < 4.0)


def test_plate_inputs_are_validated_with_named_errors():
    values = resolve(PLATE_PLANT_PARAMETERS, {}, 'plant_node')
    with pytest.raises(ConfigError, match='plant_node.initial_position.*magnet 1.*outside the stops'):
        build_plate_plant(dict(values, initial_position=[0.0185, 0.02, 0.0]))
    with pytest.raises(ConfigError, match='driver_time_constant_s'):
        resolve(PLATE_PLANT_PARAMETERS, {'driver_time_constant_s': 0.0}, 'plant_node')
    allocation = resolve(ALLOCATION_PARAMETERS, {'method': 'exact_inverse', 'dofs': ['heave', 'roll', 'pitch'],
                                                 'gap_names': ['gap_1', 'gap_2', 'gap_3'],
                                                 'geometry': 'explicit', 'magnet_geometry': [1.0] * 8,
                                                 'magnet_kv': [1e-5] * 3,
                                                 'safe_volts': [0.0] * 3}, 'allocation_node')
    with pytest.raises(ConfigError, match='allocation_node.magnet_geometry.*8 values'):
        build_allocation(allocation)
    with pytest.raises(ConfigError, match='allocation_node.magnet_kv.*one entry per coil'):
        build_allocation(dict(allocation, magnet_geometry=[x for row in GEOMETRY for x in row], magnet_kv=[1e-5]))
    with pytest.raises(ConfigError, match='allocation.dofs.*name its coil'):
        DirectVoltage(5.0, ['heave'], ['gap_1', 'gap_2', 'gap_3'])
    lead = resolve(LEAD_PARAMETERS, {'dof': 'gap_1', 'min_effort': 5.0, 'max_effort': 0.0}, 'lead_node')
    with pytest.raises(ConfigError, match='max_effort'):
        build_lead(lead)


def test_direct_allocation_turns_off_the_coils_without_a_loop():
    direct = DirectVoltage(5.0, ['gap_1'], ['gap_1', 'gap_2', 'gap_3'])
    assert direct.volts([3.1]) == [3.1, 0.0, 0.0]
    assert direct.volts([7.0]) == [5.0, 0.0, 0.0]
    assert DirectVoltage(5.0, ['gap_1', 'gap_2', 'gap_3'], ['gap_1', 'gap_2', 'gap_3']).volts([1, -1, 9]) == [1, 0.0, 5.0]
