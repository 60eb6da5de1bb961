"""The seed-001 scenarios in the no-ROS closed loop (the same models the nodes run).

Tolerances: the seed's sec. 5.8 figures come from linear double-integrator
models in continuous time; here the plant is nonlinear (F = k_v (v/z)^2 with
the measured-gap inverse law), sampled at 5 kHz with a zero-order hold, and the
velocity is integrated from sampled accelerometers.  The re-simulation in
docs/seeds/001_costa_vehicle.md sec. 10.2 gives t_s 0.474 s and d_e 1.393 mm; the sampled loop settles a little
earlier and overshoots ~1.5 points less.  So: t_r within 5 %, M_p within
3 points, d_e within 7 %, t_s within 15 %.
"""

import numpy as np
import pytest

from maglev_bringup.analysis.metrics import compute_metrics
from maglev_bringup.compile.scenario import compile_scenario
from maglev_bringup.simulate.closed_loop import ClosedLoop


def _metrics(path):
    plan = compile_scenario(path)
    return compute_metrics(ClosedLoop(plan).run().arrays(), plan)


def test_heave_step_with_ideal_sensors_lands_near_the_seed():
    metrics = _metrics('config/scenarios/costa_heave_step.yaml')
    heave = metrics['signals']['heave']
    assert metrics['stable'], metrics['stability']
    assert heave['reference_step']['rise_time_s'] == pytest.approx(0.092, rel=0.05)
    assert heave['reference_step']['overshoot_pct'] == pytest.approx(39.6, abs=3.0)
    assert heave['reference_step']['settling_time_s'] == pytest.approx(0.48, rel=0.15)
    assert heave['disturbance']['peak_deviation'] == pytest.approx(1.4e-3, rel=0.07)
    assert heave['disturbance']['settling_time_s'] < 0.7   # seed: t_p < 0.7 s
    assert heave['final'] == pytest.approx(5.0e-3, abs=1e-6)


# Sec. 5.8 roll, pitch, torsion and SISO cases, against the re-simulation (docs/seeds/001_costa_vehicle.md sec. 10.2) of the
# printed closed loops (t_r, t_s, M_p, d_e), with the tolerances of the heave case.  Roll
# and torsion run with the sensors on the magnets, as the seed's linear models assume
# (config/rigs/costa_vehicle_colocated.yaml); pitch needs no change (l/2 = L).
@pytest.mark.parametrize('case, signal, rise, settle, overshoot, peak', [
    ('roll', 'roll', 0.092, 0.471, 39.5, 0.00579),
    ('pitch', 'pitch', 0.091, 0.465, 39.5, 0.00422),
    ('torsion', 'torsion', 0.068, 0.340, 38.9, 0.00310),
    ('siso', 'gap_1', 0.090, 0.461, 39.4, 1.32e-3),
])
def test_section_5_8_designs_land_near_the_seed(case, signal, rise, settle, overshoot, peak):
    metrics = _metrics(f'config/scenarios/costa_{case}_step.yaml')
    assert metrics['stable'], metrics['stability']
    entry = metrics['signals'][signal]
    assert entry['reference_step']['rise_time_s'] == pytest.approx(rise, rel=0.05)
    assert entry['reference_step']['overshoot_pct'] == pytest.approx(overshoot, abs=3.0)
    assert entry['reference_step']['settling_time_s'] == pytest.approx(settle, rel=0.15)
    assert entry['disturbance']['peak_deviation'] == pytest.approx(peak, rel=0.07)
    assert entry['disturbance']['settling_time_s'] < 0.7


def test_roll_on_the_real_sensor_geometry_is_stiffer_than_the_seed_assumed(scenario_file):
    """Sensors at b/2 = 0.2485 m, magnets at B = 0.1575 m: the inverse force law fed with the
    sensor gaps adds ~5.5 kN m/rad of roll stiffness, so the same design barely overshoots."""
    colocated = _metrics('config/scenarios/costa_roll_step.yaml')
    real = _metrics(scenario_file('costa_roll_step', rig='costa_vehicle', initial={'heave': 5e-3},
                                  references={'roll': [{'time_s': 2.0, 'value': -0.008, 'ramp_s': 0.0}]},
                                  metrics={'disturbance': {'signal': 'roll', 'time_s': 3.0}}))
    assert real['stable'], real['stability']
    assert real['signals']['roll']['disturbance']['peak_deviation'] < \
        0.7 * colocated['signals']['roll']['disturbance']['peak_deviation']


def test_coil_dynamics_add_lag_and_need_supply_headroom(scenario_file):
    """The R-L coils behind the current loop (rig costa_vehicle_coils) lag the seed's static
    stage: more overshoot, same steady state (2 s after the load step: at 1 s the slow integral mode
    of both is still a few micrometres from it)."""
    static = _metrics(scenario_file('costa_heave_step', control_rate_hz=1000.0))
    coils = _metrics(scenario_file('costa_heave_step_coils', control_rate_hz=1000.0))
    assert coils['stable'], coils['stability']
    assert coils['signals']['heave']['reference_step']['overshoot_pct'] > \
        static['signals']['heave']['reference_step']['overshoot_pct'] + 3.0
    assert coils['signals']['heave']['final'] == pytest.approx(static['signals']['heave']['final'], abs=1e-6)


def test_a_supply_without_headroom_cannot_lift_the_vehicle(private_config, scenario_file):
    """25 V cannot drive the 2.6 A needed at the 7.5 mm rest gap through 10 ohm: no lift."""
    rig = private_config / 'rigs' / 'costa_vehicle_coils.yaml'
    rig.write_text(rig.read_text().replace('supply_volts: 55.0', 'supply_volts: 25.0'))
    metrics = _metrics(scenario_file('costa_heave_step_coils', control_rate_hz=1000.0, duration_s=3.0))
    assert not metrics['stable'] and metrics['stability'] == 'never lifted off: a magnet stayed on or near a stop through the run'


def test_sensor_offset_with_sensor_models_is_rejected():
    metrics = _metrics('config/scenarios/costa_sensor_offset.yaml')
    assert metrics['stable'], metrics['stability']
    signals = metrics['signals']
    for gap in ('gap_1', 'gap_2', 'gap_3', 'gap_4'):
        assert signals[gap]['final'] == pytest.approx(5.0e-3, abs=0.15e-3)
    # The loop holds the *measured* gap 4 at 5 mm: the true gap ends 0.6 mm wider.
    assert signals['gap_4']['final_true'] - signals['gap_4']['final'] == pytest.approx(0.6e-3, abs=0.15e-3)
    assert signals['heave']['rms_points'] == 488


def test_a_run_that_loses_levitation_is_reported_not_crashed(scenario_file):
    """200 kg on a 97.6 kg vehicle: the magnets saturate at 5 V and the body drops onto its pads."""
    path = scenario_file('costa_heave_step', duration_s=1.5, control_rate_hz=1000.0,
                         initial={'heave': 5.0e-3}, references=None,
                         disturbances={'added_mass': [{'time_s': 0.5, 'value_kg': 200.0}]},
                         metrics={'disturbance': {'signal': 'heave', 'time_s': 0.5}})
    metrics = _metrics(path)
    assert metrics['stable'] is False
    assert metrics['stability'] == 'magnet 1, 2, 3, 4 touched a stop at t = 0.529 s, after lift-off'
    assert metrics['signals']['heave']['final_true'] == pytest.approx(7.5e-3, abs=0.1e-3)


def test_rigid_rlq_lets_the_uncontrolled_torsion_drift_as_in_fig_6_1():
    """Seed 001 ch. 6: the rigid-body set holds z, phi, theta but not xi; the non-rigid set holds all."""
    rigid = compile_scenario('config/scenarios/costa_sensor_offset_rigid.yaml')
    arrays = ClosedLoop(rigid).run().arrays()
    metrics = compute_metrics(arrays, rigid)
    xi = arrays['true_position'][:, 3]
    t = arrays['time']
    assert not metrics['stable'] and metrics['stability'].startswith('magnet 4 touched a stop at t = 2.0')
    assert abs(xi[-1]) > 2e-3 and abs(xi[-1]) > 3 * abs(xi[t <= 2.0][-1])   # growing torsion
    nonrigid = compile_scenario('config/scenarios/costa_sensor_offset.yaml')
    held = ClosedLoop(nonrigid).run().arrays()['true_position'][:, 3]
    # Held: the measured torsion returns to 0, so the true one keeps the offset's share,
    # 0.6 mm / (2 b) ~ 0.6 mrad, after a transient below 2 mrad.
    assert np.max(np.abs(held)) < 2e-3 and abs(held[-1]) == pytest.approx(0.6e-3 / 0.994, abs=0.1e-3)
    assert abs(xi[-1]) > 5 * abs(held[-1])


def test_seed_002_published_gains_lose_the_ball_and_the_redesign_tracks():
    """Seed 002's gains were placed on a model missing a factor 2 (a21 = g/x0): on the
    nonlinear plant of its own eq. 10 the ball is lost; the same poles placed on the correct
    linearisation levitate it through the steps and the load."""
    published = _metrics('config/scenarios/mota_ball_published.yaml')
    assert not published['stable']
    redesign = _metrics('config/scenarios/mota_ball_redesign.yaml')
    assert redesign['stable'], redesign['stability']
    heave = redesign['signals']['heave']
    assert heave['final'] == pytest.approx(0.011, abs=0.05e-3)
    assert heave['reference_step']['overshoot_pct'] < 25.0
    assert heave['disturbance']['settling_time_s'] < 2.5


def test_seed_000_tuning_3_holds_small_steps_on_the_nonlinear_beam_but_not_its_headline_step():
    """Notes sec. 5.4: around 0.001 rad the nonlinear loop behaves as the linear one (M_p ~7 %,
    T_s ~0.87 s for +0.1 mrad); the seed's step to 0.028 rad runs away (the i^2 / sin^2 law and
    a gravity restoring torque m g r / J of only 0.021 rad/s^2)."""
    small = _metrics('config/scenarios/rabelo_beam_small_step.yaml')
    assert small['stable'], small['stability']
    step = small['signals']['pitch']['reference_step']
    assert step['overshoot_pct'] == pytest.approx(7.4, abs=2.0)
    assert step['settling_time_s'] == pytest.approx(0.87, abs=0.1)
    headline = _metrics('config/scenarios/rabelo_beam_headline_step.yaml')
    assert not headline['stable']
    assert headline['signals']['pitch']['reference_step']['overshoot_pct'] > 100.0
