"""identify.experiment_fit: an experiment's RMS table as a residual, its fit with one set held out, the
fitted rig file, and bad input refused before any fitting."""

import math
import os

import numpy as np
import pytest
import yaml

from maglev_bringup.compile.scenario import compile_spec, load_rig
from maglev_bringup.identify.experiment_fit import (VERDICT_PENALTY, build_problem, evaluate_table, fit_experiment,
                                                    rig_document, rig_values, write_results)
from maglev_common.validation import ConfigError

TABLE_6_1 = 'config/experiments/costa_table_6_1.yaml'
#: The torsion of the round trip: a 40 rad/s resonance (the prototype's upper one, seed 001 sec. 2.5)
#: at damping ratio 0.1, k = I_t w^2, c = 2 zeta I_t w (I_t = 5.9156 kg m^2), on which the rigid RLQ
#: set, whose loops leave torsion to the plant, levitates.
TRUE_STIFFNESS, TRUE_DAMPING = 9464.96, 47.3248
#: The round trip's parameters and starts: 74 % of each true value.
ROUND_TRIP_PARAMS = 'rig.plant.stiffness[3]=7000@4000:16000,rig.plant.damping[3]=35@15:100'
ROUND_TRIP_SETS = ('costa_rlq_rigid', 'costa_rlq_nonrigid')


def _model_column(controllers, values):
    """The model's own RMS column and verdict of ``controllers`` on costa_sensor_offset at ``values``
    (``{path: value}``)."""
    from maglev_bringup.analysis.metrics import compute_metrics
    from maglev_bringup.compile.scenario import load_yaml
    from maglev_bringup.simulate.closed_loop import ClosedLoop
    spec = dict(load_yaml('config/scenarios/costa_sensor_offset.yaml', 'scenario'), controllers=controllers)
    plan = compile_spec(spec, 'roundtrip', [(f'test {p}', p, v) for p, v in values.items()])
    loop = ClosedLoop(plan)
    metrics = compute_metrics(loop.run().arrays(), plan, not loop.failure)
    return {s: metrics['signals'][s]['rms_deviation'] for s in metrics['signals']}, metrics['stable']


def _experiment(tmp_path, values, sets=('costa_rlq_nonrigid', 'costa_rlq_siso'), flip=()):
    """An experiment file whose "seed" columns are the model's own at ``values``; the verdicts of the
    sets in ``flip`` reversed."""
    runs = []
    for controllers in sets:
        rms, stable = _model_column(controllers, values)
        runs.append({'label': controllers, 'controllers': controllers,
                     'seed': {'stable': bool(stable) != (controllers in flip), 'rms': rms}})
    path = tmp_path / 'experiment.yaml'
    path.write_text(yaml.safe_dump({'name': 'roundtrip', 'scenario': 'costa_sensor_offset', 'runs': runs}))
    return str(path)


TORSION = {'rig.plant.stiffness[3]': TRUE_STIFFNESS, 'rig.plant.damping[3]': TRUE_DAMPING}


def test_the_residual_is_zero_at_the_seed_column_s_own_parameters_and_deterministic(tmp_path):
    path = _experiment(tmp_path, TORSION, ROUND_TRIP_SETS)
    problem = build_problem(path, ROUND_TRIP_PARAMS, 'costa_rlq_nonrigid')
    assert [s.role for s in problem.sets] == ['fitted', 'left_out']
    assert len(problem.rows()) == 9      # eight RMS cells and the verdict of the fitted set
    truth = problem.residual([TRUE_STIFFNESS, TRUE_DAMPING])
    assert np.all(truth == 0.0)
    away = problem.residual([7000.0, 35.0])
    assert np.array_equal(away, problem.residual([7000.0, 35.0]))   # common random numbers
    # The torsion RMS grows as the stiffness and damping fall (log ratio > 0).
    assert away[problem.rows().index('costa_rlq_rigid: xi')] > 0.3


def test_a_verdict_that_differs_from_the_seed_s_is_a_penalty_row(tmp_path):
    """The non-rigid set levitates; a seed that calls it unstable makes it a verdict-only set (its RMS
    is not fitted) whose one row is the penalty."""
    path = _experiment(tmp_path, TORSION, ROUND_TRIP_SETS, flip=('costa_rlq_nonrigid',))
    problem = build_problem(path, ROUND_TRIP_PARAMS, '')
    assert [s.role for s in problem.sets] == ['fitted', 'verdict']
    residual = problem.residual([TRUE_STIFFNESS, TRUE_DAMPING])
    assert problem.rows()[-2:] == ['costa_rlq_rigid: verdict', 'costa_rlq_nonrigid: verdict']
    assert residual[-1] == VERDICT_PENALTY and np.all(residual[:-1] == 0.0)
    # Below about 5000 N m/rad the rigid set's torsion drifts to a stop: its verdict row is the penalty.
    assert problem.residual([4000.0, TRUE_DAMPING])[-2] == VERDICT_PENALTY


def test_the_shipped_table_s_rigid_set_enters_by_its_verdict_only():
    problem = build_problem(TABLE_6_1, 'rig.plant.stiffness[3]=591.56@0:20000', 'H2/Hinf / rigid')
    roles = {s.label: s.role for s in problem.sets}
    assert roles == {'RLQ / rigid': 'verdict', 'RLQ / non-rigid': 'fitted', 'RLQ / SISO': 'fitted',
                     'H2/Hinf / rigid': 'left_out'}
    rows = problem.rows()
    assert 'RLQ / rigid: verdict' in rows and not any(r.startswith('RLQ / rigid: z') for r in rows)
    assert not any(r.startswith('H2/Hinf') for r in rows)
    assert len(rows) == 1 + 2 * (8 + 1)


@pytest.mark.parametrize('leave_out, params, named', [
    ('H2/Hinf', 'rig.plant.stiffness[3]=591.56@0:20000', "'H2/Hinf' is not a set of costa_table_6_1"),
    ('H2/Hinf / rigid', 'rig.plant.torsional_stiffness=10@0:100', '--params rig.plant.torsional_stiffness'),
    ('H2/Hinf / rigid', 'rig.plant.stiffness[4]=10@0:100', '--params rig.plant.stiffness[4]'),
    ('H2/Hinf / rigid', 'duration_s=5@1:10', '--params duration_s'),
    ('H2/Hinf / rigid', 'rig.plant.current_loop_gain=400@50:5000', '--params rig.plant.current_loop_gain'),
])
def test_bad_input_is_refused_before_fitting_naming_it(leave_out, params, named):
    with pytest.raises(ConfigError) as error:
        build_problem(TABLE_6_1, params, leave_out)
    assert named in str(error.value)


def test_leaving_out_the_only_fitted_set_is_refused(tmp_path):
    path = _experiment(tmp_path, TORSION, sets=('costa_rlq_nonrigid',))
    with pytest.raises(ConfigError, match="leaving out 'costa_rlq_nonrigid' leaves no set"):
        build_problem(path, 'rig.plant.stiffness[3]=7000@4000:16000', 'costa_rlq_nonrigid')


def test_the_fitted_rig_file_extends_its_rig_with_only_the_fitted_values(tmp_path, monkeypatch):
    problem = build_problem(TABLE_6_1, 'rig.plant.stiffness[3]=591.56@0:20000,rig.gap_sensors.noise_volts',
                            'H2/Hinf / rigid')
    text = rig_document(problem, {'rig.plant.stiffness[3]': 596.3031, 'rig.gap_sensors.noise_volts': 0.0049},
                        'costa_vehicle_fit_test', 'a header\nsecond line')
    assert text.startswith('# a header\n# second line\n')
    document = yaml.safe_load(text)
    assert document['extends'] == 'costa_vehicle'
    assert document['plant'] == {'stiffness': [0.0, 0.0, 0.0, 596.303]}
    assert document['gap_sensors'] == {'noise_volts': 0.0049}
    rigs = tmp_path / 'rigs'
    rigs.mkdir()
    (rigs / 'costa_vehicle_fit_test.yaml').write_text(text)
    for name in ('costa_vehicle',):
        (rigs / f'{name}.yaml').write_text(open(f'config/rigs/{name}.yaml', encoding='utf-8').read())
    monkeypatch.setattr('maglev_bringup.compile.scenario.config_dir', lambda: str(tmp_path))
    merged = load_rig('costa_vehicle_fit_test')
    assert merged['plant']['stiffness'] == [0.0, 0.0, 0.0, 596.303]
    assert merged['plant']['mass'] == 97.6 and merged['gap_sensors']['adc_bits'] == 12


@pytest.mark.distributed
def test_round_trip_recovers_a_torsional_stiffness_and_damping_and_predicts_the_left_out_set(tmp_path):
    """The "seed" columns are the model's own at a 40 rad/s, zeta 0.1 torsion (the rigid RLQ set's
    column fitted, the non-rigid set's left out); from 74 % of each, one start, two workers: the
    stiffness within 3 %, the damping (whose effect on the RMS is flatter) within 10 %, and the left-out
    column predicted within 5 % in every cell.  The residual's jitter (sensor quantisation: the RMS
    figures move by ~0.2 % in jumps) is the floor: the fit ends where the cost is ~1e-5, not at 0."""
    path = _experiment(tmp_path, TORSION, ROUND_TRIP_SETS)
    problem = build_problem(path, ROUND_TRIP_PARAMS, 'costa_rlq_nonrigid')
    outcome = fit_experiment(problem, starts=1, workers=2, max_evaluations=30)
    stiffness, damping = outcome.fit.values
    assert stiffness == pytest.approx(TRUE_STIFFNESS, rel=0.03)
    assert damping == pytest.approx(TRUE_DAMPING, rel=0.10)
    assert not any(outcome.fit.undetermined)
    left = next(s for s in outcome.table['sets'] if s['role'] == 'left_out')
    for signal, cell in left['cells'].items():
        assert cell['ratio'] == pytest.approx(1.0, abs=0.05), signal
    paths = write_results(outcome, str(tmp_path / 'out'), 'roundtrip_fit')
    identified = yaml.safe_load(open(paths['identified'], encoding='utf-8'))
    assert identified['parameters']['rig.plant.stiffness[3]']['value'] == pytest.approx(stiffness)
    assert identified['left_out'] == 'costa_rlq_nonrigid' and identified['workers'] == 2
    rig = yaml.safe_load(open(paths['rig'], encoding='utf-8'))
    assert rig['plant']['damping'][3] == pytest.approx(damping, rel=1e-5)
    assert math.isfinite(identified['wall_time_s'])


def test_the_shipped_fitted_rig_gives_the_seed_s_four_verdicts_and_the_documented_cells(monkeypatch):
    """config/rigs/costa_vehicle_table_6_1_fit.yaml (docs/comparison.md, Table 6.1): every set's verdict
    as the seed's, the held-out H2/Hinf's included; its heave RMS 0.18 of the seed's, the non-rigid
    set's 2.22."""
    monkeypatch.setenv('MAGLEV_CONFIG_DIR', os.path.join(os.getcwd(), 'config'))
    problem = build_problem(TABLE_6_1, 'rig.plant.stiffness[3]@1000:40000', 'H2/Hinf / rigid',
                            rig='costa_vehicle_table_6_1_fit')
    assert problem.parameters[0].start == 17465.4
    table = evaluate_table(problem, rig_values(problem, {}))
    sets = {s['label']: s for s in table['sets']}
    assert {label: s['stable'] for label, s in sets.items()} == {
        'RLQ / rigid': False, 'RLQ / non-rigid': True, 'RLQ / SISO': True, 'H2/Hinf / rigid': True}
    assert sets['H2/Hinf / rigid']['cells']['heave']['ratio'] == pytest.approx(0.18, abs=0.005)
    assert sets['RLQ / non-rigid']['cells']['heave']['ratio'] == pytest.approx(2.22, abs=0.005)
    assert table['ranking'] == ['H2/Hinf / rigid', 'RLQ / non-rigid', 'RLQ / SISO', 'RLQ / rigid']
    assert table['seed_ranking'] == ['RLQ / non-rigid', 'RLQ / SISO', 'H2/Hinf / rigid', 'RLQ / rigid']
