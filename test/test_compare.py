"""maglev compare: the Table 6.1 experiment under the four seed-001 controller sets."""

import json
import os
import subprocess

import pytest

from maglev_bringup.studies.compare import load_experiment, rank
from maglev_common.validation import ConfigError

EXPERIMENT = 'config/experiments/costa_table_6_1.yaml'


def test_the_ranking_rule_gives_the_seeds_order_on_the_seeds_table():
    experiment = load_experiment(EXPERIMENT)
    results = [(r['label'], r['seed_stable'], r['seed_rms']) for r in experiment['runs']]
    assert rank(results) == ['RLQ / non-rigid', 'RLQ / SISO', 'H2/Hinf / rigid', 'RLQ / rigid']


def test_bad_experiments_name_the_field(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text('scenario: costa_sensor_offset\nruns: [{label: a, controllers: costa_rlq_rigid, '
                    'seed: {rms: {gap_9: 1.0}}}]\n')
    with pytest.raises(ConfigError, match=r'experiment.runs\[0\].seed.rms.gap_9: unknown key'):
        load_experiment(str(path))
    path.write_text('scenario: costa_sensor_offset\nruns: [{label: a}]\n')
    with pytest.raises(ConfigError, match=r'experiment.runs\[0\].controllers: is required'):
        load_experiment(str(path))


def test_table_6_1_outcomes_and_ranking(tmp_path):
    """Seed: non-rigid RLQ best, SISO RLQ second, rigid RLQ unstable (uncontrolled torsion).

    The H2/Hinf set is where this model departs from the seed: with torsion neither
    controlled nor stiffened, it drifts under both rigid sets alike (docs/comparison.md),
    so the model cannot show the seed's stable H2/Hinf run.  The SISO set settles as the
    seed's did, but its corner 4 touches the pads for 2 ms after the perturbation, so the
    whole-run verdict calls it not stable; by RMS it is still second to the non-rigid set.
    """
    done = subprocess.run(['maglev', 'compare', EXPERIMENT, '--out', str(tmp_path), '--no-ros'],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / 'comparison.json').read_text())
    outcome = {r['label']: r['stable'] for r in summary['runs']}
    assert outcome == {'RLQ / rigid': False, 'RLQ / non-rigid': True, 'RLQ / SISO': False,
                       'H2/Hinf / rigid': False}
    reasons = {r['label']: r['stability'] for r in summary['runs']}
    assert reasons['RLQ / SISO'] == 'magnet 4 touched a stop at t = 2.092 s, after lift-off'
    assert summary['ranking'][0] == 'RLQ / non-rigid'
    rms = {r['label']: r['rms'] for r in summary['runs']}
    siso_over_best = [rms['RLQ / SISO'][s] / rms['RLQ / non-rigid'][s] for s in ('roll', 'pitch', 'torsion')]
    assert all(ratio > 1.0 for ratio in siso_over_best)                      # the seed's order of the two
    # The uncontrolled torsion: an order of magnitude above the sets that control it (seed: 11.7e-4 vs 2e-4).
    assert rms['RLQ / rigid']['torsion'] > 10 * rms['RLQ / non-rigid']['torsion']
    assert rms['RLQ / non-rigid']['torsion'] < rms['RLQ / SISO']['torsion']   # seed: 1.97e-4 < 3.03e-4
    table = (tmp_path / 'comparison.md').read_text()
    assert '| xi RMS [rad] |' in table and 'unstable (' in table
    for name in ('gaps.png', 'dofs.png'):
        assert (tmp_path / name).stat().st_size > 10000
    assert set(rms['RLQ / SISO']) == {'gap_1', 'gap_2', 'gap_3', 'gap_4', 'heave', 'roll', 'pitch', 'torsion'}


def test_a_run_whose_controller_set_does_not_fit_the_rig_is_refused_before_anything_runs(tmp_path):
    path = tmp_path / 'mixed.yaml'
    path.write_text('scenario: costa_sensor_offset\nruns: [{label: a, controllers: costa_rlq_rigid}, '
                    '{label: b, controllers: mota_ball_redesign}]\n')
    with pytest.raises(ConfigError, match=r"experiment.runs\[1\] \(mota_ball_redesign\): controllers.dofs: "
                                          r"\['heave'\] is not a controller set of the ems_vehicle rig"):
        load_experiment(str(path))


@pytest.mark.graph
def test_compare_in_the_composed_graph_leaves_runs_the_report_reads_back(tmp_path):
    """The ball experiment through the node graph: one run directory per set with its bag,
    and `maglev report` recomputes each run's metrics from the bag exactly."""
    done = subprocess.run(['maglev', 'compare', 'config/experiments/mota_ball_published_vs_redesign.yaml',
                           '--out', str(tmp_path), '--composed'], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / 'comparison.json').read_text())
    assert {r['label']: r['stable'] for r in summary['runs']} == {
        'published (printed linearisation)': False, 'redesign (exact linearisation)': True}
    report = subprocess.run(['maglev', 'report', str(tmp_path / 'mota_ball_redesign')], capture_output=True,
                            text=True, timeout=300)
    assert report.returncode == 0, report.stderr
    assert 'matches metrics.json: True' in report.stdout


@pytest.mark.parametrize('name', sorted(os.path.splitext(f)[0] for f in os.listdir('config/experiments')))
def test_every_shipped_experiment_loads_with_all_its_runs(name):
    experiment = load_experiment(f'config/experiments/{name}.yaml')
    assert len(experiment['runs']) >= 2
