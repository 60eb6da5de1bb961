"""Dotted-path overrides: ``--set PATH=VALUE`` of maglev run, compare and sweep, and a scenario's ``overrides``."""

import json
import subprocess

import pytest
import yaml

from maglev_bringup.cli import build_parser
from maglev_bringup.compile.overrides import parse_assignment, parse_path
from maglev_bringup.compile.scenario import compile_scenario, load_yaml
from maglev_bringup.studies.compare import load_experiment
from maglev_bringup.studies.sweep import Point, load_sweep, point_documents, run_point
from maglev_common.validation import ConfigError

HEAVE = 'config/scenarios/costa_heave_step.yaml'
BALL = 'config/experiments/mota_ball_published_vs_redesign.yaml'


def _parameters(plan):
    return {node.name: node.parameters for node in plan.nodes}


def test_paths_name_their_document():
    assert parse_path('p', 'rig.plant.stiffness[3]') == ('rig', ['plant', 'stiffness', 3])
    assert parse_path('p', 'controller_set.controllers.heave.inverse_rho') == \
        ('controller_set', ['controllers', 'heave', 'inverse_rho'])
    assert parse_path('p', 'disturbances.added_mass[0].value_kg') == \
        ('scenario', ['disturbances', 'added_mass', 0, 'value_kg'])
    assert parse_path('p', 'rig') == ('scenario', ['rig'])     # the scenario's rig name
    with pytest.raises(ConfigError, match="p: 'rig.plant.k v': 'k v' is not a key"):
        parse_path('p', 'rig.plant.k v')


def test_a_value_is_read_as_yaml():
    assert parse_assignment('references.heave[0].value=4.5e-3') == ('references.heave[0].value', 4.5e-3)
    assert parse_assignment('control_rate_hz=5000') == ('control_rate_hz', 5000)
    assert parse_assignment('coil_kv=[7.0e-4, 7.1e-4]') == ('coil_kv', [7.0e-4, 7.1e-4])
    assert parse_assignment('sensors=ideal') == ('sensors', 'ideal')
    with pytest.raises(ConfigError, match=r"--set: 'control_rate_hz' must be PATH=VALUE"):
        parse_assignment('control_rate_hz')
    with pytest.raises(ConfigError, match=r'--set coil_kv: .* is not a YAML value'):
        parse_assignment('coil_kv=[1, 2')


def test_overrides_change_the_plan_and_only_what_they_name():
    base = _parameters(compile_scenario(HEAVE))
    plan = compile_scenario(HEAVE, [('control_rate_hz', 1000), ('references.heave[0].value', 4.5e-3),
                                    ('rig.plant.mass', 90.0),
                                    ('controller_set.controllers.heave.inverse_rho', 700.0)])
    changed = _parameters(plan)
    assert plan.control_rate_hz == 1000.0
    assert changed['heave_rlq']['reference_steps.values'] == [4.5e-3]
    assert changed['heave_rlq']['inverse_rho'] == 700.0 != base['heave_rlq']['inverse_rho']
    assert changed['plant_node']['mass'] == 90.0 != base['plant_node']['mass']
    assert all(changed[n]['control_rate_hz'] == 1000.0 for n in changed if 'control_rate_hz' in changed[n])
    # Nothing else moved: the roll controller differs from the base only in its rate.
    assert {k for k in base['roll_rlq'] if base['roll_rlq'][k] != changed['roll_rlq'][k]} == {'control_rate_hz'}


@pytest.mark.parametrize('overrides, message', [
    ([('rig.plant.mass', -1.0)],
     r'--set rig.plant.mass: plant_node.mass: -1 is outside the allowed range \[0, 100000\] kg'),
    ([('control_rate_hz', 1e6)], r'--set control_rate_hz: 1e\+06 is outside the allowed range \[1, 100000\] Hz'),
    ([('references.heave[0].value', 0.02)],
     r'--set references.heave\[0\].value: 0.02 is outside the allowed range \[0.0005, 0.0075\]'),
    ([('references.heave[3].value', 1e-3)],
     r'--set references.heave\[3\].value: references.heave has no element \[3\] \(it has 1\)'),
    ([('references.roll[0].value', 1e-3)], r'--set references.roll\[0\].value: references.roll is not set'),
    ([('contrl_rate_hz', 5000)], r'--set contrl_rate_hz: unknown key; allowed keys are'),
    ([('rig.plant.nope', 1.0)], r'--set rig.plant.nope: plant_node.nope: unknown parameter'),
    ([('rig', 'nope')], r"--set rig: rigs: cannot read .*nope.yaml"),
    # The error is named by the override that causes it, not by the first one given.
    ([('control_rate_hz', 1000), ('rig.plant.mass', 'heavy')],
     r"--set rig.plant.mass: plant_node.mass: 'heavy' is not a number \(kg\)"),
])
def test_a_bad_override_is_refused_naming_its_path(overrides, message):
    with pytest.raises(ConfigError, match=message):
        compile_scenario(HEAVE, overrides)


def test_the_scenarios_own_overrides_apply_and_set_replaces_them(tmp_path):
    spec = load_yaml(HEAVE, 'scenario')
    path = tmp_path / 'heavy.yaml'
    path.write_text(yaml.safe_dump(dict(spec, overrides={'rig.plant.mass': 99.0, 'duration_s': 3.0})))
    assert compile_scenario(str(path)).node('plant_node').parameters['mass'] == 99.0
    plan = compile_scenario(str(path), [('rig.plant.mass', 95.0)])
    assert plan.node('plant_node').parameters['mass'] == 95.0 and plan.duration_s == 3.0
    path.write_text(yaml.safe_dump(dict(spec, overrides={'rig.plant.mass': -1.0})))
    with pytest.raises(ConfigError, match=r'overrides.rig.plant.mass: plant_node.mass: -1 is outside'):
        compile_scenario(str(path))


def test_run_records_its_overrides_so_the_record_compiles_to_the_same_plan(tmp_path):
    overrides = ['control_rate_hz=500', 'duration_s=2.5', 'rig.plant.mass=95.0']
    done = subprocess.run(['maglev', 'run', 'config/scenarios/costa_sensor_offset.yaml', '--no-ros',
                           '--out', str(tmp_path)] + [a for o in overrides for a in ('--set', o)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    metrics = json.loads((tmp_path / 'metrics.json').read_text())
    assert metrics['control_rate_hz'] == 500.0 and metrics['sim_time_s'] == pytest.approx(2.5)
    record = yaml.safe_load((tmp_path / 'scenario.yaml').read_text())
    assert record['overrides'] == {'control_rate_hz': 500, 'duration_s': 2.5, 'rig.plant.mass': 95.0}
    assert record['control_rate_hz'] == 1000.0     # the file's own value, overridden
    assert _parameters(compile_scenario(str(tmp_path / 'scenario.yaml'))) == _parameters(
        compile_scenario('config/scenarios/costa_sensor_offset.yaml', [parse_assignment(o) for o in overrides]))


def test_run_refuses_a_bad_override_with_exit_status_2(tmp_path):
    done = subprocess.run(['maglev', 'run', HEAVE, '--no-ros', '--out', str(tmp_path / 'run'),
                           '--set', 'rig.plant.mass=-1'], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert 'invalid option: --set rig.plant.mass: plant_node.mass: -1 is outside the allowed range' in done.stderr
    assert not (tmp_path / 'run').exists()
    done = subprocess.run(['maglev', 'run', HEAVE, '--no-ros', '--out', str(tmp_path / 'run'),
                           '--set', 'control_rate_hz'], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "--set: 'control_rate_hz' must be PATH=VALUE" in done.stderr


def test_compare_sets_the_value_on_every_run(tmp_path):
    done = subprocess.run(['maglev', 'compare', BALL, '--no-ros', '--out', str(tmp_path),
                           '--set', 'references.heave[1].value=0.0115'], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    for controllers in ('mota_ball_published', 'mota_ball_redesign'):
        plan = compile_scenario(str(tmp_path / controllers / 'scenario.yaml'))
        assert plan.controller == controllers
        assert plan.node('heave_state_feedback').parameters['reference_steps.values'] == [0.013, 0.0115]
    # The redesign levitates: it settles on the new reference.
    metrics = json.loads((tmp_path / 'mota_ball_redesign' / 'metrics.json').read_text())
    assert metrics['signals']['heave']['final'] == pytest.approx(0.0115, abs=1e-4)
    with pytest.raises(ConfigError, match=r'--set duration_s: -1 is outside the allowed range'):
        load_experiment(BALL, [('duration_s', -1.0)])


def test_sweep_sets_the_value_on_every_point_and_a_rerun_with_another_value_reruns_them():
    sweep = load_sweep('config/sweeps/costa_robustness_small.yaml', [('duration_s', 2.5)])
    base = load_yaml(sweep.scenario, 'scenario')
    assert {point_documents(base, p, 'x')[0].duration_s for p in sweep.points} == {2.5}
    plain = load_sweep('config/sweeps/costa_robustness_small.yaml')
    assert not {p.key() for p in sweep.points} & {p.key() for p in plain.points}
    with pytest.raises(ConfigError, match=r'--set rig.plant.mass: plant_node.mass: -1 is outside'):
        load_sweep('config/sweeps/costa_robustness_small.yaml', [('rig.plant.mass', -1.0)])
    # A point carries the overrides to the worker that runs it.
    row = run_point(sweep.scenario, 'no-ros', Point(0, {'noise_seed': 2}, (('rig.plant.mass', 'heavy'),)))
    assert row['error'] == "sweep point 0 (noise_seed = 2): plant_node.mass: 'heavy' is not a number (kg)"


def test_run_compare_and_sweep_take_repeated_set_options():
    for argv in (['run', HEAVE, '--out', 'x'], ['compare', BALL, '--out', 'x'], ['sweep', 'y.yaml', '--out', 'x']):
        args = build_parser().parse_args(argv + ['--set', 'duration_s=1.5', '--set', 'rig.plant.mass=90.0'])
        assert args.overrides == [('duration_s', 1.5), ('rig.plant.mass', 90.0)]


@pytest.mark.distributed
def test_maglev_sweep_runs_its_points_with_the_set_value(tmp_path):
    sweep = tmp_path / 'one.yaml'
    sweep.write_text(yaml.safe_dump({'scenario': 'costa_payload_step',
                                     'grid': [{'path': 'rig.plant.magnet_kv', 'scale': [1.0]}]}))
    out = tmp_path / 'out'
    tables = []
    for extra in ([], ['--set', 'disturbances.added_mass[0].value_kg=30.0']):
        done = subprocess.run(['maglev', 'sweep', str(sweep), '--out', str(out), '--workers', '1'] + extra,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stdout + done.stderr
        assert '0 reused' in done.stdout     # the second sweep's point is another point
        tables.append((out / 'results.csv').read_text())
    # docs/sweeps.md: the nominal vehicle holds itself unloaded, not with 30 kg.
    import io

    import pandas as pd
    stable = [bool(pd.read_csv(io.StringIO(t))['stable'][0]) for t in tables]
    assert stable == [True, False]
    assert json.loads((out / 'sweep.json').read_text())['overrides'] == {'disturbances.added_mass[0].value_kg': 30.0}
