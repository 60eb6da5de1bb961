"""maglev sweep: points validated before anything runs, one run per point on Dask, a table that does
not depend on the cluster, reruns that skip finished points."""

import os
import shutil
import socket
import subprocess
import sys
import time

import pandas as pd
import pytest
import yaml

from maglev_bringup.compile.scenario import load_yaml
from maglev_bringup.studies.sweep import Point, load_sweep, point_documents, run_point
from maglev_common.validation import ConfigError

SMALL = 'config/sweeps/costa_robustness_small.yaml'


@pytest.mark.parametrize('name', sorted(os.path.splitext(f)[0] for f in os.listdir('config/sweeps')))
def test_every_shipped_sweep_compiles_every_point(name):
    sweep = load_sweep(f'config/sweeps/{name}.yaml')
    assert sweep.points and len({p.key() for p in sweep.points}) == len(sweep.points)


def test_the_small_robustness_sweep_is_the_grid_product():
    sweep = load_sweep(SMALL)
    assert [p.values for p in sweep.points][:2] == [
        {'rig.plant.magnet_kv': {'scale': 0.7}, 'disturbances.added_mass[0].value_kg': 0.0},
        {'rig.plant.magnet_kv': {'scale': 0.7}, 'disturbances.added_mass[0].value_kg': 30.0}]
    assert len(sweep.points) == 6


def _sweep_file(tmp_path, **spec):
    path = tmp_path / 'sweep.yaml'
    path.write_text(yaml.safe_dump(dict({'scenario': 'costa_payload_step'}, **spec)))
    return str(path)


@pytest.mark.parametrize('spec, message', [
    ({'grid': [{'path': 'rig.plant.nope', 'scale': [1.0]}]},
     r'sweep point 0 \(rig.plant.nope = x1\): rig.plant.nope: is not set: a scale needs a base value'),
    ({'grid': [{'path': 'rig.plant.mass', 'values': [-1.0]}]},
     r'sweep point 0 \(rig.plant.mass = -1\): plant_node.mass: -1 is outside the allowed range \[0, 100000\] kg'),
    ({'grid': [{'path': 'rig.plant.mass'}]}, r'sweep.grid\[0\]: needs one of values or scale'),
    ({'grid': [{'paths': ['rig.plant.mass', 'noise_seed'], 'values': [[90.0]]}]},
     r'sweep.grid\[0\].values\[0\]: must hold one value per path \(2\)'),
    ({'monte_carlo': {'samples': 3, 'parameters': [{'path': 'noise_seed', 'uniform': [2, 1]}]}},
     r'sweep.monte_carlo.parameters\[0\].uniform: \[2, 1\] must not fall'),
    ({}, 'sweep: needs one of grid or monte_carlo'),
])
def test_a_bad_sweep_is_refused_naming_the_field(tmp_path, spec, message):
    with pytest.raises(ConfigError, match=message):
        load_sweep(_sweep_file(tmp_path, **spec))


def test_a_monte_carlo_sample_is_reproducible_from_its_seed(tmp_path):
    spec = {'monte_carlo': {'samples': 4, 'seed': 7, 'parameters': [
        {'path': 'rig.plant.magnet_kv', 'scale_uniform': [0.9, 1.1]},
        {'path': 'noise_seed', 'integers': [1, 1000]}]}}
    first, second = (load_sweep(_sweep_file(tmp_path, **spec)) for _ in range(2))
    assert [p.values for p in first.points] == [p.values for p in second.points]
    assert all(0.9 <= p.values['rig.plant.magnet_kv']['scale'] <= 1.1 for p in first.points)


def test_a_point_that_fails_is_a_row_with_its_error_not_an_exception():
    row = run_point(os.path.abspath('config/scenarios/costa_payload_step.yaml'), 'no-ros',
                    Point(3, {'rig.plant.mass': -1.0}))
    assert row['index'] == 3 and row['stable'] is False
    assert 'plant_node.mass' in row['error']


def _free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


@pytest.mark.distributed
def test_a_scheduler_and_two_workers_give_the_embedded_clusters_table(tmp_path):
    embedded = tmp_path / 'embedded'
    done = subprocess.run(['maglev', 'sweep', SMALL, '--out', str(embedded), '--workers', '2'],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    dask = shutil.which('dask') or os.path.join(os.path.dirname(sys.executable), 'dask')
    processes = [subprocess.Popen([dask, 'scheduler', '--host', '127.0.0.1', '--port', str(port), '--no-dashboard'],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        processes += [subprocess.Popen([dask, 'worker', address, '--nthreads', '1', '--no-dashboard'],
                                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(2)]
        from dask.distributed import Client
        deadline = time.monotonic() + 60
        while True:
            try:
                with Client(address, timeout=5) as client:
                    client.wait_for_workers(2, timeout=60)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        remote = tmp_path / 'remote'
        done = subprocess.run(['maglev', 'sweep', SMALL, '--out', str(remote), '--scheduler', address],
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stdout + done.stderr
    finally:
        for process in processes:
            process.terminate()
        for process in processes:
            process.wait(timeout=30)
    assert '2 workers' in done.stdout
    a = pd.read_csv(embedded / 'results.csv', keep_default_na=False)
    b = pd.read_csv(remote / 'results.csv', keep_default_na=False)
    pd.testing.assert_frame_equal(a, b)
    assert (embedded / 'results.csv').read_bytes() == (remote / 'results.csv').read_bytes()
    assert pd.read_parquet(remote / 'results.parquet').shape == a.shape
    # What the study shows (docs/sweeps.md): the nominal plant holds the unloaded vehicle, a 30 %
    # k_v error from the start does not.
    stable = dict(zip(zip(a['rig.plant.magnet_kv (scale)'], a['disturbances.added_mass[0].value_kg']), a['stable']))
    assert stable[(1.0, 0.0)] and not stable[(0.7, 0.0)] and not stable[(1.3, 0.0)]
    # A rerun skips the finished points and writes the same table.
    again = subprocess.run(['maglev', 'sweep', SMALL, '--out', str(embedded), '--workers', '2'],
                           capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and '6 reused' in again.stdout, again.stdout + again.stderr
    assert (embedded / 'results.csv').read_bytes() == (remote / 'results.csv').read_bytes()
    assert (embedded / 'stability_map.png').stat().st_size > 10000


def test_a_point_naming_another_controller_set_takes_that_set(tmp_path):
    sweep = load_sweep(_sweep_file(tmp_path, scenario='costa_sensor_offset_rigid', grid=[
        {'path': 'controllers', 'values': ['costa_rlq_rigid', 'costa_hinf_rigid']},
        {'path': 'controller_set.controllers.heave.inertia', 'values': [97.6]}]))
    base = load_yaml(sweep.scenario, 'scenario')
    kinds = [[n.executable for n in point_documents(base, p, 'x')[0].controller_nodes()] for p in sweep.points]
    assert kinds == [['rlq_node'] * 3, ['hinf_node'] * 3]
    with pytest.raises(ConfigError, match=r"sweep point 0 \(controllers = nope\): controllers: "):
        load_sweep(_sweep_file(tmp_path, grid=[{'path': 'controllers', 'values': ['nope']}]))


def test_an_aliased_yaml_entry_is_edited_only_where_the_path_points(tmp_path):
    # dasilva_plate_lead.yaml writes gap_2 and gap_3 as aliases of gap_1 (*point).
    sweep = load_sweep(_sweep_file(tmp_path, scenario='dasilva_plate_three_leads', grid=[
        {'path': 'controller_set.controllers.gap_1.gain', 'values': [-925.0]}]))
    base = load_yaml(sweep.scenario, 'scenario')
    plan, _ = point_documents(base, sweep.points[0], 'x')
    assert [n.parameters['gain'] for n in plan.controller_nodes()] == [-925.0, -3000.0, -3000.0]
