"""``maglev identify``: departures from the rig file recorded in a bag, with the sensor noise on, fitted back.

Each run is ``costa_identification`` (steps in heave, roll, pitch and torsion, 500 Hz, next_tick) recorded
by the composed graph with ``--set`` departures; the fit starts from the rig file (the run's own
overrides are dropped), fits from 2.5 s on (the start-up's stop contacts and the heave and roll steps
out: the pitch and torsion steps in) and predicts the last 20 % it left out.  The tolerances are a few
standard errors of the fit, which the sensor noise and quantisation set.
"""

import json
import os
import shutil
import subprocess

import numpy as np
import pytest
import yaml

from maglev_bringup.identify.fit import Bounded, least_squares_fit
from maglev_bringup.identify.run_fit import load_run
from maglev_common.validation import ConfigError

SCENARIO = 'config/scenarios/costa_identification.yaml'
#: Departures: run A the body (mass +5 kg; a torsional stiffness of 590 N m/rad, a 10 rad/s mode of
#: I_t = 5.9 kg m^2, with 12 N m s/rad of damping, a damping ratio of 0.1), run B a magnet (k_v of magnet
#: 2 -10 %) and a sensor (gap sensor 4's slope +3 %, its calibration left as it was).
DEPARTURES = {
    'A': {'rig.plant.mass': 102.6, 'rig.plant.stiffness': [0.0, 0.0, 0.0, 590.0],
          'rig.plant.damping': [0.0, 0.0, 0.0, 12.0]},
    'B': {'rig.plant.magnet_kv': [6.0e-4, 6.48e-4, 6.1e-4, 7.8e-4],
          'rig.gap_sensors.slopes': [0.83e-3, 0.79e-3, 0.83e-3, 0.855e-3]},
}


def maglev(*args, check=True):
    done = subprocess.run(['maglev', *args], capture_output=True, text=True, timeout=900)
    if check:
        assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return done


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    """The recorded runs, ``{name: run directory}``."""
    root = tmp_path_factory.mktemp('identify')
    out = {}
    for name, departures in DEPARTURES.items():
        sets = [arg for path, value in departures.items() for arg in ('--set', f'{path}={json.dumps(value)}')]
        maglev('run', SCENARIO, '--out', str(root / name), '--composed', *sets)
        out[name] = str(root / name)
    return out


def identify(run, out, params, *extra):
    maglev('identify', run, '--params', params, '--out', str(out), '--starts', '1', '--workers', '2',
           '--from-s', '2.5', *extra)
    with open(os.path.join(out, 'identified.json'), encoding='utf-8') as stream:
        return json.load(stream)


@pytest.mark.graph
@pytest.mark.distributed
def test_the_body_is_identified_back_open_loop(runs, tmp_path):
    found = identify(runs['A'], tmp_path, 'rig.plant.mass,rig.plant.stiffness[3]@0:3000,rig.plant.damping[3]@0:100')
    values = {p: e['value'] for p, e in found['parameters'].items()}
    assert found['removed_overrides'] == list(DEPARTURES['A'])    # started from the rig file, not the run's values
    assert values['rig.plant.mass'] == pytest.approx(102.6, rel=0.005)
    assert values['rig.plant.stiffness[3]'] == pytest.approx(590.0, rel=0.15)
    assert values['rig.plant.damping[3]'] == pytest.approx(12.0, abs=8.0)
    for path, entry in found['parameters'].items():
        assert not entry['undetermined'] and entry['bound_hit'] is None, path
        assert abs(entry['value'] - {'rig.plant.mass': 102.6, 'rig.plant.stiffness[3]': 590.0,
                                     'rig.plant.damping[3]': 12.0}[path]) < 4 * entry['standard_error'] + 1e-9, path
    # The fit leaves the noise: the weighted residual is about one noise level, in and out of the fit.
    assert found['fit']['weighted_rms'] < 1.2
    held = found['held_out']
    assert held['samples'] > 200 and held['fitted'] < 1.2 and held['rig_file'] > 3 * held['fitted']
    rig = yaml.safe_load(open(tmp_path / 'costa_vehicle_identified.yaml', encoding='utf-8'))
    assert rig['extends'] == 'costa_vehicle' and rig['plant']['mass'] == pytest.approx(values['rig.plant.mass'])
    assert rig['plant']['stiffness'][:3] == [0.0, 0.0, 0.0]
    assert (tmp_path / 'residuals_sensor_volts.png').stat().st_size > 10_000
    assert 'Held-out samples' in (tmp_path / 'report.md').read_text()


@pytest.mark.graph
@pytest.mark.distributed
def test_what_the_windows_cannot_tell_is_reported_undetermined(runs, tmp_path):
    """0.02 s windows see the 10 rad/s torsion's stiffness but hardly its damping: the damping is reported
    with its standard error and no value, and left out of the fitted rig."""
    found = identify(runs['A'], tmp_path, 'rig.plant.mass,rig.plant.stiffness[3]@0:3000,rig.plant.damping[3]@0:100',
                     '--window-s', '0.02')
    damping = found['parameters']['rig.plant.damping[3]']
    assert damping['undetermined'] and damping['value'] is None
    assert damping['standard_error'] >= 0.5 * max(abs(damping['fitted']), 1e-9)
    assert found['parameters']['rig.plant.mass']['value'] == pytest.approx(102.6, rel=0.01)
    rig = yaml.safe_load(open(tmp_path / 'costa_vehicle_identified.yaml', encoding='utf-8'))
    assert 'damping' not in rig['plant'] and 'undetermined by the run: rig.plant.damping[3]' in \
        (tmp_path / 'costa_vehicle_identified.yaml').read_text()


@pytest.mark.graph
@pytest.mark.distributed
def test_a_magnet_and_a_sensor_are_identified_back_from_a_bare_bag(runs, tmp_path):
    bag = os.path.join(runs['B'], 'bag')     # as a bag recorded from hardware: no run directory around it
    found = identify(bag, tmp_path, 'rig.plant.magnet_kv[1],rig.gap_sensors.slopes[3]', '--scenario', SCENARIO)
    values = {p: e['value'] for p, e in found['parameters'].items()}
    assert found['removed_overrides'] == []
    assert values['rig.plant.magnet_kv[1]'] == pytest.approx(6.48e-4, rel=0.01)
    assert values['rig.gap_sensors.slopes[3]'] == pytest.approx(0.855e-3, rel=0.005)
    rig = yaml.safe_load(open(tmp_path / 'costa_vehicle_identified.yaml', encoding='utf-8'))
    assert rig['plant']['magnet_kv'][0] == 6.0e-4 and rig['plant']['magnet_kv'][1] == pytest.approx(6.48e-4, rel=0.01)


@pytest.mark.graph
@pytest.mark.distributed
def test_the_closed_loop_replay_identifies_the_mass(runs, tmp_path):
    found = identify(runs['A'], tmp_path, 'rig.plant.mass,rig.plant.stiffness[3]@0:3000', '--replay', 'closed_loop')
    mass = found['parameters']['rig.plant.mass']
    assert mass['value'] == pytest.approx(102.6, rel=0.01)
    assert found['held_out']['fitted'] < found['held_out']['rig_file']
    assert (tmp_path / 'residuals_coil_volts.png').exists() and (tmp_path / 'residuals_measured_position.png').exists()


@pytest.mark.graph
@pytest.mark.distributed
def test_bad_input_is_refused_before_any_fit(runs, tmp_path):
    for params, expected in (('rig.plant.weight', 'rig.plant.weight: names no parameter'),
                             ('control_rate_hz', 'names no parameter of the model'),
                             ('rig.plant.magnet_kv', 'is a list of 4'),
                             ('rig.gap_sensors.noise_volts', 'the open_loop replay cannot see it: the replay is noiseless'),
                             ('rig.measurement.cutoff_rad_s', 'the open_loop replay cannot see it')):
        done = maglev('identify', runs['A'], '--params', params, '--out', str(tmp_path / 'x'), '--workers', '1',
                      check=False)
        assert done.returncode == 2 and expected in done.stderr, (params, done.stderr[-2000:])
        assert not (tmp_path / 'x' / 'identified.json').exists()
    no_bag = tmp_path / 'no_bag'
    no_bag.mkdir()
    shutil.copy(os.path.join(runs['A'], 'scenario.yaml'), no_bag)
    done = maglev('identify', str(no_bag), '--params', 'rig.plant.mass', '--out', str(tmp_path / 'x'), check=False)
    assert done.returncode == 2 and 'has no bag' in done.stderr
    # The ball's scenario on the vehicle's bag: its sensor topic is not in the bag.
    done = maglev('identify', os.path.join(runs['A'], 'bag'), '--params', 'rig.plant.mass', '--out',
                  str(tmp_path / 'x'), '--scenario', 'config/scenarios/mota_ball_published.yaml', check=False)
    assert done.returncode == 2 and '/maglev/position_sensors/volts' in done.stderr, done.stderr[-2000:]


def test_a_parameter_the_data_cannot_determine_is_reported_so():
    t = np.linspace(0.0, 1.0, 200)
    data = 3.0 * np.exp(-2.0 * t) + 0.01 * np.random.default_rng(1).standard_normal(t.size)

    def evaluate(points):   # c enters the model only through a + c: the data fix the sum, not c
        return [((x[0] + x[2]) * np.exp(-x[1] * t) - data) / 0.01 for x in points]
    result = least_squares_fit(evaluate, [Bounded('a', 1.0, 0.1, 10.0), Bounded('b', 1.0, 0.0, 10.0),
                                          Bounded('c', 1.0, 0.0, 5.0)], starts=2)
    assert result.values[0] + result.values[2] == pytest.approx(3.0, rel=0.01)
    assert result.values[1] == pytest.approx(2.0, rel=0.02) and not result.undetermined[1]
    assert result.undetermined[0] and result.undetermined[2]


def test_a_run_without_its_scenario_is_refused(tmp_path):
    with pytest.raises(ConfigError, match='the scenario of the run is needed'):
        load_run(str(tmp_path), 'rig.plant.mass', 'open_loop')


@pytest.mark.realtime
@pytest.mark.distributed
def test_a_wall_clock_run_through_the_emulated_device_is_identified_back(tmp_path):
    """The same departures on the wall clock: the bag holds the A/D's volts and the graph's commands, and the
    device's log the command in force at every tick (a missed deadline held one a period longer)."""
    run = tmp_path / 'run'
    sets = [arg for path, value in DEPARTURES['A'].items() for arg in ('--set', f'{path}={json.dumps(value)}')]
    for _ in range(2):
        done = maglev('run', SCENARIO, '--out', str(run), '--realtime', '--composed', *sets, check=False)
        if done.returncode == 0:
            break
        # A machine too busy to hold 500 Hz (every core loaded) misses a fifth of its deadlines and the driver
        # lands the rig: the run, not the identification, failed (test_wall_clock holds the run itself).
        said = done.stdout + done.stderr
        assert 'FAILED: not levitating: a safe state' in said and 'deadlines' in said, said[-3000:]
    else:
        pytest.fail('twice the machine missed too many deadlines to hold the wall-clock run, so there is no '
                    'wall-clock record to identify: ' + said[-300:])
    found = identify(str(run), tmp_path / 'fit', 'rig.plant.mass,rig.plant.stiffness[3]@0:3000,'
                                                 'rig.plant.damping[3]@0:100')
    values = {p: e['value'] for p, e in found['parameters'].items()}
    assert found['samples'] == 2501      # the scenario's samples, not the device's landing after them
    assert values['rig.plant.mass'] == pytest.approx(102.6, rel=0.005)
    assert values['rig.plant.stiffness[3]'] == pytest.approx(590.0, rel=0.15)
    assert found['fit']['weighted_rms'] < 1.2 and found['held_out']['fitted'] < 1.2
