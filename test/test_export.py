"""maglev export: a run's bag as one table per topic (MATLAB, CSV, Parquet), read back exactly."""

import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest
from scipy.io import loadmat

from maglev_bringup.analysis.bag import BagWriter, read_messages, typestore
from maglev_bringup.analysis.export import export_run
from maglev_common.timebase import stamp_seconds
from maglev_common.validation import ConfigError

VEHICLE_DOFS = ['heave', 'roll', 'pitch', 'torsion']
GAPS = ['gap_1', 'gap_2', 'gap_3', 'gap_4']
SAMPLES = range(998, 1003)    # at 1 kHz: the stamps cross a second


def _vehicle_messages(rng):
    """``[(topic, msgtype, message)]`` of a vehicle run's topics, five samples, full-precision values."""
    store = typestore()
    types = store.types
    Time, Header = types['builtin_interfaces/msg/Time'], types['std_msgs/msg/Header']
    out = []
    for k in SAMPLES:
        header = Header(stamp=Time(sec=k // 1000, nanosec=(k % 1000) * 1_000_000), frame_id='base_link_frd')
        out += [
            ('/maglev/dof_state', 'maglev_msgs/msg/DofState', types['maglev_msgs/msg/DofState'](
                header=header, sample=k, names=VEHICLE_DOFS, position=rng.normal(size=4), velocity=rng.normal(size=4))),
            ('/maglev/gap_state', 'maglev_msgs/msg/DofState', types['maglev_msgs/msg/DofState'](
                header=header, sample=k, names=GAPS, position=rng.normal(size=4), velocity=rng.normal(size=4))),
            ('/maglev/roll/effort', 'maglev_msgs/msg/DofEffort', types['maglev_msgs/msg/DofEffort'](
                header=header, sample=k, dof='roll', effort=rng.normal(), reference=rng.normal(), error=rng.normal())),
            ('/maglev/heave/effort', 'maglev_msgs/msg/DofEffort', types['maglev_msgs/msg/DofEffort'](
                header=header, sample=k, dof='heave', effort=rng.normal(), reference=rng.normal(), error=rng.normal())),
            ('/maglev/truth', 'maglev_msgs/msg/PlantTruth', types['maglev_msgs/msg/PlantTruth'](
                header=header, sample=k, dof_names=VEHICLE_DOFS, dof_position=rng.normal(size=4),
                dof_velocity=rng.normal(size=4), magnet_gaps=rng.normal(size=4), sensor_gaps=rng.normal(size=4),
                sensor_accelerations=rng.normal(size=4), coil_volts=rng.normal(size=4),
                magnet_forces=rng.normal(size=4), coil_currents=rng.normal(size=4),
                at_stop=np.array([k % 2 == 0, False, True, False]), added_mass=rng.normal())),
            ('/maglev/gap_sensors/volts', 'maglev_msgs/msg/SensorSample', types['maglev_msgs/msg/SensorSample'](
                header=header, sample=k, channel_ids=GAPS, volts=rng.normal(size=4))),
            ('/maglev/coil_command', 'maglev_msgs/msg/CoilCommand', types['maglev_msgs/msg/CoilCommand'](
                header=header, sample=k, volts=rng.normal(size=4), safe_state=k == 1000)),
            ('/clock', 'rosgraph_msgs/msg/Clock', types['rosgraph_msgs/msg/Clock'](clock=header.stamp)),
            ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', types['diagnostic_msgs/msg/DiagnosticArray'](
                header=header, status=[types['diagnostic_msgs/msg/DiagnosticStatus'](
                    level=0, name='/maglev/plant_node', message='ok', hardware_id='simulation',
                    values=[types['diagnostic_msgs/msg/KeyValue'](key='last_sample', value=str(k))])])),
        ]
    return store, out


def _write_bag(path, store, messages):
    writer = BagWriter(str(path))
    for i, (topic, msgtype, message) in enumerate(messages):
        writer.add_topic(topic, msgtype)
        writer.write(topic, 1_700_000_000_000_000_000 + 1000 * i, store.serialize_cdr(message, msgtype))
    writer.close()


def _per_element(prefix, names, values, unit):
    return {f'{prefix}_{name}_{unit(name)}': v for name, v in zip(names, values)}


def _coordinate(name):
    return 'm' if name == 'heave' or name.startswith('gap') else 'rad'


def _indexed(prefix, values, unit):
    return {f'{prefix}_{i + 1}' + (f'_{unit}' if unit else ''): v for i, v in enumerate(values)}


def _expected(topic, message):
    """The columns the export must hold for one vehicle message (written out here, not derived)."""
    if topic == '/clock':
        return {'time_s': stamp_seconds(message.clock.sec, message.clock.nanosec)}
    row = {'time_s': stamp_seconds(message.header.stamp.sec, message.header.stamp.nanosec),
           'frame_id': message.header.frame_id, 'sample': message.sample}
    if topic in ('/maglev/dof_state', '/maglev/gap_state'):
        row.update(_per_element('position', message.names, message.position, _coordinate))
        row.update(_per_element('velocity', message.names, message.velocity, lambda n: _coordinate(n) + '_per_s'))
    elif topic.endswith('/effort'):
        force = 'N' if message.dof == 'heave' else 'N_m'
        unit = _coordinate(message.dof)
        row.update({'dof': message.dof, f'effort_{force}': message.effort, f'reference_{unit}': message.reference,
                    f'error_{unit}': message.error})
    elif topic == '/maglev/truth':
        row.update(_per_element('dof_position', message.dof_names, message.dof_position, _coordinate))
        row.update(_per_element('dof_velocity', message.dof_names, message.dof_velocity,
                                lambda n: _coordinate(n) + '_per_s'))
        for field, unit in (('magnet_gaps', 'm'), ('sensor_gaps', 'm'), ('sensor_accelerations', 'm_per_s2'),
                            ('coil_volts', 'V'), ('magnet_forces', 'N'), ('coil_currents', 'A'), ('at_stop', '')):
            row.update(_indexed(field, getattr(message, field), unit))
        row['added_mass_kg'] = message.added_mass
    elif topic == '/maglev/gap_sensors/volts':
        row.update(_per_element('volts', message.channel_ids, message.volts, lambda n: 'V'))
    elif topic == '/maglev/coil_command':
        row.update(_indexed('volts', message.volts, 'V'))
        row['safe_state'] = message.safe_state
    return row


def _read_back(fmt, out, name):
    """``{column: list}`` of one exported table, as the format's usual reader gives it."""
    if fmt == 'mat':
        return {k: list(v) for k, v in loadmat(str(out), simplify_cells=True)[name].items()}
    frame = pd.read_csv(out / f'{name}.csv', keep_default_na=False) if fmt == 'csv' else \
        pd.read_parquet(out / f'{name}.parquet')
    return {k: list(frame[k]) for k in frame.columns}


@pytest.fixture
def vehicle_run(tmp_path):
    run = tmp_path / 'run'
    run.mkdir()
    shutil.copyfile('config/scenarios/costa_sensor_offset.yaml', run / 'scenario.yaml')
    store, messages = _vehicle_messages(np.random.default_rng(3))
    _write_bag(run / 'bag', store, messages)
    return run


@pytest.mark.parametrize('fmt', ['mat', 'csv', 'parquet'])
def test_every_topic_reads_back_exactly_with_units_in_its_names(vehicle_run, tmp_path, fmt):
    out = tmp_path / ('run.mat' if fmt == 'mat' else 'tables')
    tables, left_out = export_run(str(vehicle_run), fmt, str(out))
    assert left_out == {'/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'}
    names = {t.topic: t.name for t in tables}
    assert names == {'/maglev/dof_state': 'maglev_dof_state', '/maglev/gap_state': 'maglev_gap_state',
                     '/maglev/roll/effort': 'maglev_roll_effort', '/maglev/heave/effort': 'maglev_heave_effort',
                     '/maglev/truth': 'maglev_truth', '/maglev/gap_sensors/volts': 'maglev_gap_sensors_volts',
                     '/maglev/coil_command': 'maglev_coil_command', '/clock': 'clock'}
    bag = {}
    for topic, _, timestamp, message in read_messages(str(vehicle_run / 'bag')):
        bag.setdefault(topic, []).append((timestamp, message))
    for topic, name in names.items():
        table = _read_back(fmt, out, name)
        rows = [dict(_expected(topic, m), bag_time_ns=t) for t, m in bag[topic]]
        assert set(table) == set(rows[0]), topic
        for column in rows[0]:
            assert table[column] == [row[column] for row in rows], (topic, column)
    if fmt == 'mat':
        assert loadmat(str(out), simplify_cells=True)['topic_names'] == {n: t for t, n in names.items()}
        assert loadmat(str(out), simplify_cells=True)['maglev_dof_state']['time_s'].shape == (len(SAMPLES),)


def test_the_units_follow_the_rig(tmp_path):
    """The beam's gap is its angle and its magnet force a torque; a point lead's effort is a coil voltage."""
    from maglev_bringup.analysis.export import Units
    from maglev_bringup.compile.scenario import compile_scenario
    beam = Units(compile_scenario('config/scenarios/rabelo_beam_small_step.yaml'))
    assert beam.unit('maglev_msgs/msg/PlantTruth', 'magnet_gaps', '1', None) == 'rad'
    assert beam.unit('maglev_msgs/msg/PlantTruth', 'magnet_forces', '1', None) == 'N_m'
    assert beam.unit('maglev_msgs/msg/DofState', 'velocity', 'hall_1', None) == 'rad_per_s'
    plate = Units(compile_scenario('config/scenarios/dasilva_plate_three_leads.yaml'))
    effort = typestore().types['maglev_msgs/msg/DofEffort']
    gap_effort = effort(header=None, sample=0, dof='gap_1', effort=0.0, reference=0.0, error=0.0)
    assert plate.unit('maglev_msgs/msg/DofEffort', 'effort', None, gap_effort) == 'V'
    assert plate.unit('maglev_msgs/msg/DofEffort', 'reference', None, gap_effort) == 'm'
    decoupled = Units(compile_scenario('config/scenarios/dasilva_plate_decoupled.yaml'))
    roll_effort = effort(header=None, sample=0, dof='roll', effort=0.0, reference=0.0, error=0.0)
    assert decoupled.unit('maglev_msgs/msg/DofEffort', 'effort', None, roll_effort) == 'N_m'


def test_a_run_without_a_bag_is_refused_naming_it(tmp_path):
    run = tmp_path / 'no_ros'
    done = subprocess.run(['maglev', 'run', 'config/scenarios/costa_sensor_offset.yaml', '--no-ros',
                           '--set', 'duration_s=2.5', '--out', str(run)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    with pytest.raises(ConfigError, match=r'run: .*no_ros has no bag \(bag/metadata.yaml\): a --no-ros or '
                                          r'--no-bag run records none'):
        export_run(str(run), 'csv', str(tmp_path / 'tables'))
    done = subprocess.run(['maglev', 'export', str(run), '--format', 'mat', '--out', str(tmp_path / 'r.mat')],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and 'has no bag' in done.stderr
    assert not (tmp_path / 'r.mat').exists()


@pytest.mark.graph
def test_a_graph_runs_bag_exports_the_same_tables_in_every_format(tmp_path):
    """The ball in the composed graph: every recorded topic in every format, equal to the bag's messages."""
    run = tmp_path / 'ball'
    done = subprocess.run(['maglev', 'run', 'config/scenarios/mota_ball_redesign.yaml', '--composed', '--out', str(run),
                           '--set', 'duration_s=1.5', '--set', 'metrics={}'], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    frames = {}
    for fmt in ('mat', 'csv', 'parquet'):
        out = tmp_path / ('ball.mat' if fmt == 'mat' else fmt)
        done = subprocess.run(['maglev', 'export', str(run), '--format', fmt, '--out', str(out)],
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        assert '/diagnostics (diagnostic_msgs/msg/DiagnosticArray) left out' in done.stdout
        frames[fmt] = {name: _read_back(fmt, out, name) for name in
                       ('maglev_truth', 'maglev_heave_effort', 'maglev_coil_command', 'clock')}
    assert frames['mat'] == frames['csv'] == frames['parquet']
    efforts = [(t, m) for topic, _, t, m in read_messages(str(run / 'bag'), {'/maglev/heave/effort'})]
    table = frames['parquet']['maglev_heave_effort']
    assert len(efforts) == 151
    assert table['effort_V'] == [m.effort for _, m in efforts]             # the ball's effort is its coil voltage
    assert table['reference_m'] == [m.reference for _, m in efforts]
    assert table['bag_time_ns'] == [t for t, _ in efforts]
    assert table['time_s'] == [stamp_seconds(m.header.stamp.sec, m.header.stamp.nanosec) for _, m in efforts]
    truth = frames['mat']['maglev_truth']
    assert truth['sample'] == list(range(151)) and 'magnet_forces_1_N' in truth
