"""Graph tests: real node processes over DDS (needs the built workspace: source ./env.sh)."""

import subprocess

import numpy as np
import pytest

from maglev_bringup.analysis.accounting import clock_period_samples
from maglev_bringup.compile.scenario import compile_scenario
from maglev_bringup.run.graph import run_graph
from maglev_bringup.run.launcher import executable_path
from maglev_bringup.simulate.closed_loop import ClosedLoop

pytestmark = pytest.mark.graph


def _short_offset_plan(scenario_file, rate=1000.0, duration=0.4, controllers='costa_rlq_nonrigid'):
    path = scenario_file('costa_sensor_offset', duration_s=duration, control_rate_hz=rate, controllers=controllers,
                         disturbances={'gap_offset': {'gap_4': [{'time_s': 0.25, 'value_m': -0.6e-3}]}},
                         metrics={'rms': {'time_s': 0.25}})
    return compile_scenario(path)


@pytest.mark.parametrize('scenario, samples', [('mota_ball_redesign', 151), ('rabelo_beam_small_step', 1501),
                                               ('dasilva_plate_decoupled', 1501), ('dasilva_plate_one_point', 1501)],
                         ids=['ball (seed 002)', 'beam (seed 000)', 'plate, decoupled (seed 003)',
                              'plate, one point (seed 003)'])
def test_the_other_rigs_run_in_the_same_graph(scenario_file, tmp_path, scenario, samples):
    """Seeds 002, 000 and 003 (their plant, sensor, position measurement and controller nodes) in the
    composed graph give the no-ROS loop's samples exactly."""
    plan = compile_scenario(scenario_file(scenario, duration_s=1.5, metrics=None))
    result = run_graph(plan, str(tmp_path), composed=True)
    assert result.completed, result.failure
    graph, reference = result.record.arrays(), ClosedLoop(plan).run().arrays()
    assert graph['sample'].size == reference['sample'].size == samples
    for column in ('true_position', 'measured_position', 'effort', 'coil_volts', 'coil_currents'):
        assert np.array_equal(graph[column], reference[column]), column


@pytest.mark.parametrize('composed, controllers', [(False, 'costa_rlq_nonrigid'), (True, 'costa_rlq_nonrigid'),
                                                   (True, 'costa_rlq_rigid'), (True, 'costa_rlq_siso'),
                                                   (False, 'costa_hinf_rigid')],
                         ids=['one process per node', 'composed', 'composed rigid set', 'composed SISO set',
                              'H2/Hinf set, one process per node'])
def test_graph_equals_the_closed_loop_sample_for_sample(scenario_file, tmp_path, composed, controllers):
    plan = _short_offset_plan(scenario_file, controllers=controllers)
    result = run_graph(plan, str(tmp_path), composed=composed)
    assert result.completed, result.failure
    graph = result.record.arrays()
    reference = ClosedLoop(plan).run().arrays()
    assert graph['sample'].size == reference['sample'].size == 401
    for column in ('true_position', 'measured_position', 'measured_velocity', 'effort', 'coil_volts'):
        assert np.array_equal(graph[column], reference[column]), column


def test_main_job_at_the_seeds_5_khz(scenario_file, tmp_path):
    path = scenario_file('costa_sensor_offset', duration_s=0.3, control_rate_hz=5000.0,
                         disturbances={'gap_offset': {'gap_4': [{'time_s': 0.25, 'value_m': -0.6e-3}]}},
                         metrics={'rms': {'time_s': 0.25}})
    out = tmp_path / 'run'
    done = subprocess.run(['maglev', 'run', path, '--out', str(out)], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    import json
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['control_rate_hz'] == 5000.0
    assert metrics['samples'] == 1501, 'the monitor lost samples'
    assert metrics['sim_time_s'] == pytest.approx(0.3)
    for key in ('rig', 'controller', 'scenario', 'wall_time_s', 'real_time_factor', 'stable'):
        assert key in metrics
    assert set(metrics['signals']) == {'heave', 'roll', 'pitch', 'torsion', 'gap_1', 'gap_2', 'gap_3', 'gap_4'}
    assert (out / 'params' / 'heave_rlq.yaml').exists()
    assert 'stable:' in done.stdout
    # Every topic of the graph is in the bag; its truth samples are the run's samples.
    from maglev_bringup.analysis.bag import read_messages
    topics = {}
    truth_samples = set()
    for topic, _, _, message in read_messages(str(out / 'bag')):
        topics[topic] = topics.get(topic, 0) + 1
        if topic == '/maglev/truth':
            truth_samples.add(message.sample)
    assert truth_samples == set(range(1501))
    for topic in ('/clock', '/diagnostics', '/maglev/gap_sensors/volts', '/maglev/accelerometers/volts',
                  '/maglev/dof_state', '/maglev/gap_state', '/maglev/heave/effort', '/maglev/coil_command'):
        assert topics.get(topic, 0) > 0, topic
    # The report recomputes metrics.json from the bag alone and draws the figures.
    report = subprocess.run(['maglev', 'report', str(out), '--compare', str(out)], capture_output=True,
                            text=True, timeout=300)
    assert report.returncode == 0, report.stdout + report.stderr
    text = (out / 'report' / 'report.md').read_text()
    assert 'metrics recomputed from the bag match metrics.json: **yes**' in text
    assert 'Table 6.1, costa_rlq_nonrigid (RMS)' in text
    for figure in ('gaps.png', 'dofs.png', 'velocities.png', 'coils.png'):
        assert (out / 'report' / figure).stat().st_size > 10000, figure
    # A sqlite3 bag (the other storage of ros2 bag record) with the same messages reads the same.
    sqlite_bag = tmp_path / 'sqlite_bag'
    _copy_bag_to_sqlite3(out / 'bag', sqlite_bag)
    again = subprocess.run(['maglev', 'report', str(sqlite_bag), '--scenario', str(out / 'scenario.yaml'),
                            '--out', str(tmp_path / 'report_sqlite')], capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == 0, again.stdout + again.stderr
    sqlite_text = (tmp_path / 'report_sqlite' / 'report.md').read_text()
    table = text[text.index('| signal |'):text.index('| Table 6.1')]
    assert table in sqlite_text
    # The same bag without five coil commands: the report names the gap and fails.
    holed = tmp_path / 'holed_bag'
    _copy_bag_to_sqlite3(out / 'bag', holed, skip=('/maglev/coil_command', range(100, 105)))
    holed_report = subprocess.run(['maglev', 'report', str(holed), '--scenario', str(out / 'scenario.yaml'),
                                   '--out', str(tmp_path / 'report_holed')], capture_output=True, text=True,
                                  timeout=300)
    assert holed_report.returncode == 1
    assert 'incomplete record: /maglev/coil_command: samples 100-104 missing' in holed_report.stderr
    assert '- record: **incomplete**: /maglev/coil_command: samples 100-104 missing' in \
        (tmp_path / 'report_holed' / 'report.md').read_text()


def _copy_bag_to_sqlite3(source, target, skip=(None, ())):
    """Copy a bag into sqlite3 storage, leaving out the messages of topic ``skip[0]`` whose sample
    numbers are in ``skip[1]``."""
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer

    from maglev_bringup.analysis.accounting import cdr_sample
    with Reader(source) as reader, Writer(target, version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        connections = {c.id: writer.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data, rihs01=c.digest)
                       for c in reader.connections}
        for connection, timestamp, data in reader.messages():
            if connection.topic == skip[0] and cdr_sample(data) in skip[1]:
                continue
            writer.write(connections[connection.id], timestamp, data)


def test_a_crashed_stage_is_named(scenario_file, tmp_path):
    plan = _short_offset_plan(scenario_file)
    plan.node('accelerometer_node').parameters['adc_bits'] = 99   # the node refuses to start
    result = run_graph(plan, str(tmp_path))
    assert not result.completed
    assert result.failure == 'accelerometers (accelerometer_node) exited with status 2'
    assert 'accelerometer_node.adc_bits: 99 is outside the allowed range [0, 24]' in \
        (tmp_path / 'logs' / 'accelerometer_node.log').read_text()


def test_a_composed_node_with_a_bad_parameter_is_named(scenario_file, tmp_path):
    plan = _short_offset_plan(scenario_file)
    plan.node('accelerometer_node').parameters['adc_bits'] = 99
    result = run_graph(plan, str(tmp_path), composed=True, bag_path=str(tmp_path / 'bag'))
    assert not result.completed
    assert result.failure == 'invalid parameter accelerometer_node.adc_bits: 99 is outside the allowed range [0, 24] bit'


def test_a_composed_node_that_raises_ends_the_run_naming_the_error(scenario_file, tmp_path, monkeypatch):
    """Composed, the nodes run in the runner's process: a callback's exception ends the graph as it
    would end a container process, with the traceback in logs/container.log, and the bag closed."""
    from maglev_controllers.allocation_node import AllocationNode
    command = AllocationNode._command

    def failing(self, *args, **kwargs):
        if args[1] >= 100:   # (header, sample, volts)
            raise RuntimeError('allocation fault injected by the test')
        return command(self, *args, **kwargs)
    monkeypatch.setattr(AllocationNode, '_command', failing)
    result = run_graph(_short_offset_plan(scenario_file), str(tmp_path), composed=True, bag_path=str(tmp_path / 'bag'))
    assert not result.completed
    assert result.failure == ('a node of the composed graph raised RuntimeError: allocation fault injected by the '
                              'test (traceback in logs/container.log)')
    assert 'in failing' in (tmp_path / 'logs' / 'container.log').read_text()
    assert (tmp_path / 'bag' / 'metadata.yaml').exists()
    assert 95 <= len(result.record.complete_samples()) <= 102


@pytest.mark.parametrize('composed', [False, True], ids=['one process per node', 'composed'])
def test_a_silent_stage_is_named_and_the_run_does_not_hang(scenario_file, tmp_path, composed):
    plan = _short_offset_plan(scenario_file)
    plan.node('plant_node').parameters['startup_timeout_s'] = 8.0
    # The measurement node now rejects every accelerometer sample: it never publishes.
    plan.node('measurement_node').parameters['accel_channel_ids'] = ['a', 'b', 'c', 'd']
    result = run_graph(plan, str(tmp_path), composed=composed)
    assert not result.completed
    assert result.failure.startswith('lockstep stalled at sample 0: measurement (measurement_node) went '
                                     'silent after sample -1')


def test_a_node_rejects_a_bad_parameter_naming_it_and_its_range():
    exe = executable_path('maglev_controllers', 'rlq_node')
    done = subprocess.run([exe, '--ros-args', '-p', 'inverse_rho:=-1.0'], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2
    assert 'rlq_node.inverse_rho: -1 is outside the allowed range [1e-12, 1e+15]' in done.stderr


@pytest.mark.parametrize('actuation, logged', [
    ('on_arrival', 'roll: designed K = [-3555.04, 206.79, -27092.49], closed-loop poles (s-plane)'),
    ('next_tick', 'roll: designed K = [-3538.71, 208.24, -26623.62, 0.03], closed-loop poles (z-plane at 1000 Hz, '
                  'next_tick)'),
], ids=['on_arrival: the printed gains', 'next_tick (the default): dlqr with the delay'])
def test_rlq_node_runs_alone_and_designs_the_printed_gains(tmp_path, actuation, logged):
    exe = executable_path('maglev_controllers', 'rlq_node')
    process = subprocess.Popen([exe, '--ros-args', '-r', '__ns:=/maglev', '-p', 'dof:=roll',
                                '-p', 'inertia:=5.9156', '-p', 'inverse_rho:=700.0', '-p', f'actuation:={actuation}'],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line = ''
        for line in process.stdout:
            if 'designed K' in line:
                break
        assert logged in line
    finally:
        process.send_signal(2)
        assert process.wait(timeout=20) == 0


@pytest.mark.parametrize('scenario', ['costa_heave_step', 'costa_sensor_offset'])
def test_shipped_scenarios_leave_a_bag_metrics_and_a_matching_report(tmp_path, scenario):
    """The full shipped scenarios, composed (the same results as one process per node, tested above)."""
    out = tmp_path / scenario
    done = subprocess.run(['maglev', 'run', f'config/scenarios/{scenario}.yaml', '--out', str(out), '--composed'],
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    import json
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['stable'], metrics['stability']
    report = subprocess.run(['maglev', 'report', str(out)], capture_output=True, text=True, timeout=600)
    assert report.returncode == 0, report.stdout + report.stderr
    text = (out / 'report' / 'report.md').read_text()
    assert 'metrics recomputed from the bag match metrics.json: **yes**' in text
    assert ('seed 001 sec. 5.8 (heave)' if scenario == 'costa_heave_step' else 'Table 6.1') in text
    assert all((out / 'report' / f).exists() for f in ('gaps.png', 'dofs.png', 'velocities.png', 'coils.png'))


@pytest.mark.parametrize('composed', [True, False], ids=['composed', 'one process per node'])
def test_a_busy_machine_loses_nothing_and_changes_nothing(scenario_file, tmp_path, busy_machine, composed):
    """With a busy-loop process per core beside it, a lockstep run with a bag is still complete (every
    sample of every topic recorded, as many as were published) and bit-identical to the no-ROS loop."""
    plan = _short_offset_plan(scenario_file, duration=0.6)
    result = run_graph(plan, str(tmp_path), composed=composed, bag_path=str(tmp_path / 'bag'))
    assert result.completed, result.failure
    clock_every = clock_period_samples(plan)          # /clock every 5 ms of simulated time
    assert clock_every == 5
    for topic, counts in result.messages.items():
        expected = len(range(0, 601, clock_every)) if topic == '/clock' else 601
        assert counts['recorded'] == counts['published'] == expected, (topic, counts)
    graph, reference = result.record.arrays(), ClosedLoop(plan).run().arrays()
    assert graph['sample'].size == reference['sample'].size == 601
    for column in ('true_position', 'measured_position', 'measured_velocity', 'effort', 'coil_volts'):
        assert np.array_equal(graph[column], reference[column]), column
    from maglev_bringup.analysis.bag import read_messages
    truth = [message.sample for topic, _, _, message in read_messages(str(tmp_path / 'bag'), ['/maglev/truth'])]
    assert truth == list(range(601))
