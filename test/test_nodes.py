"""Single nodes driven from the test over DDS: fan-in, lost inputs, bad messages, parameters."""

import math
import os
import subprocess
import sys
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from maglev_msgs.msg import CoilCommand, DofEffort, DofState
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, SetParameters

from maglev_bringup.compile.plan import Role
from maglev_bringup.compile.scenario import compile_scenario
from maglev_bringup.run.launcher import executable_path, write_node_params
from maglev_common.node import SAMPLE_QOS
from maglev_controllers.config import build_rlq

pytestmark = pytest.mark.graph
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture
def ros():
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('test_driver', namespace='/maglev', context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    processes = []

    def start(package, executable, *ros_args):
        process = subprocess.Popen([executable_path(package, executable), '--ros-args', '-r', '__ns:=/maglev',
                                    *ros_args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        processes.append(process)
        return process

    def spin_until(condition, timeout=15.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if condition():
                return True
        return False

    def publish_until(publish, condition, timeout=15.0):
        """Publish, and re-publish every 0.25 s, until ``condition()`` (the lockstep re-send)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            publish()
            if spin_until(condition, timeout=0.25):
                return True
        return False

    node.publish_until = publish_until
    yield node, start, spin_until
    for process in processes:
        process.send_signal(2)
        process.wait(timeout=20)
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)


def _collect(node, msg_type, topic, qos=SAMPLE_QOS):
    received = Received()
    received.subscription = node.create_subscription(msg_type, topic, received.append, qos)
    return received


class Received(list):
    """Messages of one subscription."""


def _gap_state(sample, gaps=(5e-3, 5e-3, 5e-3, 5e-3)):
    return DofState(sample=sample, names=['gap_1', 'gap_2', 'gap_3', 'gap_4'], position=list(gaps),
                    velocity=[0.0] * 4)


def _wait_matched(spin_until, publishers, collectors):
    """Wait until the node under test is matched on every topic in both directions."""
    assert spin_until(lambda: all(p.get_subscription_count() > 0 for p in publishers)
                      and all(c.subscription.get_publisher_count() > 0 for c in collectors)), 'node not up'


def test_allocation_waits_for_every_effort_then_falls_back_to_the_safe_command(ros):
    node, start, spin_until = ros
    start('maglev_controllers', 'allocation_node', '-p', 'input_timeout_s:=0.3')
    commands = _collect(node, CoilCommand, 'coil_command')
    diagnostics = _collect(node, DiagnosticArray, '/diagnostics', 10)
    efforts = {d: node.create_publisher(DofEffort, f'{d}/effort', SAMPLE_QOS)
               for d in ('heave', 'roll', 'pitch', 'torsion')}
    gaps = node.create_publisher(DofState, 'gap_state', SAMPLE_QOS)
    _wait_matched(spin_until, list(efforts.values()) + [gaps], [commands, diagnostics])
    # Sample 0 complete: one command, the exact inverse of a pure heave effort.

    def sample_0():
        gaps.publish(_gap_state(0))
        for dof, publisher in efforts.items():
            publisher.publish(DofEffort(sample=0, dof=dof, effort=957.2 if dof == 'heave' else 0.0))
    # (On a busy machine sample 0 may itself outlast the 0.3 s timeout before all five inputs are
    # in: its safe command then comes first, and its real one once complete.)
    def answered(sample):
        return [c for c in commands if c.sample == sample and not c.safe_state]
    assert node.publish_until(sample_0, lambda: answered(0))
    assert {c.sample for c in commands} == {0}
    first = answered(0)[0]
    assert first.volts[0] == pytest.approx(5e-3 * math.sqrt(957.2 / 4 / 6.0e-4))
    # Sample 1 without the torsion effort: after the timeout, the safe command and an error.
    gaps.publish(_gap_state(1))
    for dof in ('heave', 'roll', 'pitch'):
        efforts[dof].publish(DofEffort(sample=1, dof=dof, effort=957.2 if dof == 'heave' else 0.0))
    assert spin_until(lambda: commands[-1].sample == 1)
    assert list(commands[-1].volts) == [0.0] * 4 and commands[-1].safe_state

    def lost_torsion():
        return any(s.level == DiagnosticStatus.ERROR and 'lost input torsion' in s.message
                   for d in diagnostics for s in d.status)
    assert spin_until(lost_torsion, timeout=5.0)
    # The torsion effort of sample 1 still comes (a lockstep re-send after a slow start): the sample's
    # real command follows the safe one, once (a repeat is answered from the cache, not recomputed).
    efforts['torsion'].publish(DofEffort(sample=1, dof='torsion', effort=0.0))
    assert spin_until(lambda: not commands[-1].safe_state)
    assert commands[-1].sample == 1 and commands[-1].volts[0] == pytest.approx(first.volts[0])
    counted = {}

    def counts_reported():
        for d in diagnostics:
            for status in d.status:
                values = {kv.key: kv.value for kv in status.values}
                if 'published /maglev/coil_command' in values:
                    counted.update(values)
        return counted.get('published /maglev/coil_command') == '2'
    assert spin_until(counts_reported, timeout=5.0)
    assert counted['fallback /maglev/coil_command'] == str(sum(c.safe_state for c in commands))   # 1, or 2 if busy


def test_rlq_node_rejects_a_nan_state_and_names_it(ros):
    node, start, spin_until = ros
    start('maglev_controllers', 'rlq_node', '-p', 'dof:=roll', '-p', 'inertia:=5.9156', '-p',
          'inverse_rho:=700.0', '-p', 'actuation:=on_arrival')   # the printed gains, the Tustin integral
    efforts = _collect(node, DofEffort, 'roll/effort')
    diagnostics = _collect(node, DiagnosticArray, '/diagnostics', 10)
    states = node.create_publisher(DofState, 'dof_state', SAMPLE_QOS)
    _wait_matched(spin_until, [states], [efforts, diagnostics])
    names = ['heave', 'roll', 'pitch', 'torsion']

    def samples():
        states.publish(DofState(sample=0, names=names, position=[5e-3, float('nan'), 0, 0], velocity=[0.0] * 4))
        states.publish(DofState(sample=1, names=names, position=[5e-3, 0.001, 0, 0], velocity=[0.0] * 4))
    assert node.publish_until(samples, lambda: len(efforts) >= 1)
    assert {e.sample for e in efforts} == {1}
    # u = -(K1 e + ...), e = 0 - 0.001, K1 = -3555.04, plus the first Tustin integral step.
    assert efforts[0].effort == pytest.approx(-(-3555.04 * -0.001) - (-27092.49 * -0.001) / 2000, rel=1e-4)
    assert spin_until(lambda: any('position/velocity not finite' in s.message
                                  for d in diagnostics for s in d.status), timeout=5.0)


def _set(node, spin_until, target, name, value):
    """Set a parameter through the node's service; the request is sent again if no answer comes in
    2 s (just after discovery DDS can drop the response of a server that has not matched the
    client's reader yet, although service_is_ready() is already true)."""
    client = node.create_client(SetParameters, f'{target}/set_parameters')
    assert spin_until(client.service_is_ready)
    request = SetParameters.Request(parameters=[ParameterMsg(
        name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))])
    for _ in range(5):
        future = client.call_async(request)
        if spin_until(future.done, timeout=2.0):
            return future.result().results[0]
    raise AssertionError(f'{target}/set_parameters never answered')


def _describe(node, spin_until, target, names):
    client = node.create_client(DescribeParameters, f'{target}/describe_parameters')
    assert spin_until(client.service_is_ready)
    for _ in range(5):
        future = client.call_async(DescribeParameters.Request(names=names))
        if spin_until(future.done, timeout=2.0):
            return {d.name: d for d in future.result().descriptors}
    raise AssertionError(f'{target}/describe_parameters never answered')


def test_parameters_are_validated_on_change(ros):
    node, start, spin_until = ros
    start('maglev_controllers', 'rlq_node')
    result = _set(node, spin_until, '/maglev/rlq_node', 'reference', 2.0)
    assert not result.successful
    # The node's own check answers before ROS's range check: node, parameter, range and unit.
    assert result.reason == 'rlq_node.reference: 2 is outside the allowed range [-1, 1] m or rad'
    assert _set(node, spin_until, '/maglev/rlq_node', 'reference', 4.0e-3).successful
    assert _set(node, spin_until, '/maglev/rlq_node', 'reference', 1.0).successful         # the range is inclusive
    # Inside ROS's tolerance at the bound (rel. 1e-6) but outside the range: still refused.
    edge = _set(node, spin_until, '/maglev/rlq_node', 'reference', 1.0000001)
    assert not edge.successful
    assert edge.reason == 'rlq_node.reference: 1.0000001 is outside the allowed range [-1, 1] m or rad'
    read_only = _set(node, spin_until, '/maglev/rlq_node', 'inverse_rho', 1000.0)
    assert not read_only.successful and 'read-only' in read_only.reason


def test_parameter_ranges_are_described_as_ros_ranges(ros):
    node, start, spin_until = ros
    start('maglev_controllers', 'rlq_node')
    described = _describe(node, spin_until, '/maglev/rlq_node', ['reference', 'inverse_rho', 'gains'])
    (reference,) = described['reference'].floating_point_range
    assert (reference.from_value, reference.to_value, reference.step) == (-1.0, 1.0, 0.0)
    assert described['reference'].additional_constraints == '[-1, 1] m or rad'
    (inverse_rho,) = described['inverse_rho'].floating_point_range
    assert (inverse_rho.from_value, inverse_rho.to_value) == (1e-12, 1e15) and described['inverse_rho'].read_only
    assert not described['gains'].floating_point_range     # a list: its element range is text only


NODES_WITHOUT_NUMBA = """
import sys
import rclpy
from maglev_controllers.allocation_node import AllocationNode
from maglev_controllers.rlq_node import RlqNode
from maglev_sensors.accelerometer_node import AccelerometerNode
from maglev_sensors.gap_sensor_node import GapSensorNode
from maglev_sensors.measurement_node import MeasurementNode
rclpy.init()
nodes = [factory() for factory in (GapSensorNode, AccelerometerNode, MeasurementNode, RlqNode, AllocationNode)]
print('numba imported' if 'numba' in sys.modules else 'numba not imported')
"""


def test_the_stage_processes_other_than_the_plant_do_not_import_numba():
    # Only the plant runs compiled kernels; numba's import (0.4-0.6 s of CPU) would be paid at the
    # start of every other process of a one-process-per-node run (BENCHMARKS.md, levers).
    out = subprocess.run([sys.executable, '-c', NODES_WITHOUT_NUMBA], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().splitlines()[-1] == 'numba not imported'


NODE_AS_THE_RUNNER_STARTS_IT = """
import importlib
import sys
import rclpy
plugin, name, params_file = sys.argv[1:]
rclpy.init(args=['node', '--ros-args', '-r', f'__node:={name}', '-r', '__ns:=/maglev', '--params-file', params_file])
module, cls = plugin.split(':')
node = getattr(importlib.import_module(module), cls)()
print(repr(getattr(getattr(node, 'controller', None), 'gains', None)))
print(sorted(m for m in ('control', 'scipy.signal', 'matplotlib') if m in sys.modules))
"""


def test_with_the_runners_designs_handed_over_no_vehicle_node_process_imports_python_control(tmp_path):
    # python-control pulls scipy.signal and matplotlib, 2-4 s of CPU in each process that imports it;
    # the runner designs the RLQ gains and the velocity filter and writes them into the params files.
    plan = compile_scenario(os.path.join(REPO, 'config', 'scenarios', 'costa_sensor_offset.yaml'))
    written, _ = write_node_params(plan, plan.nodes, str(tmp_path))
    handed = []
    for launch, params_file in written:
        out = subprocess.run([sys.executable, '-c', NODE_AS_THE_RUNNER_STARTS_IT, launch.plugin, launch.name,
                              params_file], capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr[-2000:]
        gains, imported = out.stdout.strip().splitlines()[-2:]
        assert imported == '[]', f'{launch.name} imports {imported}'
        if launch.role is Role.CONTROLLER:
            assert gains == repr(build_rlq(launch.parameters).law.gains)   # the ROS doubles read back exactly
            assert 'handed over by the runner (its lqr design)' in out.stderr
            handed.append(launch.dof)
    assert handed == ['heave', 'roll', 'pitch', 'torsion']
