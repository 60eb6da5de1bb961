"""container: several maglev nodes in one process on one lean executor.

The analogue of an rclcpp component container for this graph: every node
stays a separate rclpy Node with its own name, parameters and topics, but they
share one process and one :class:`~maglev_common.executor.LeanExecutor`, so a
lockstep sample costs no process wake-ups, and messages between them are
delivered in-process (as rclcpp's intra-process communication; still published
on DDS for the other processes).  ``MAGLEV_INTRA_PROCESS=0`` turns that off.  Usage::

    container --node maglev_plant/plant_node:plant_node:params/plant_node.yaml \\
              --node maglev_controllers/rlq_node:heave_rlq:params/heave_rlq.yaml ... \\
              [--namespace /maglev] [--ros-args ...]

Each ``--node`` is ``<package>/<executable>:<node name>:<params file>``.
"""

import argparse
import importlib
import sys

from maglev_common.node import run_nodes

#: Node class of each node executable.
NODE_CLASSES = {
    'maglev_plant/plant_node': 'maglev_plant.plant_node:PlantNode',
    'maglev_plant/ball_plant_node': 'maglev_plant.plant_node:BallPlantNode',
    'maglev_plant/beam_plant_node': 'maglev_plant.plant_node:BeamPlantNode',
    'maglev_plant/plate_plant_node': 'maglev_plant.plant_node:PlatePlantNode',
    'maglev_sensors/gap_sensor_node': 'maglev_sensors.gap_sensor_node:GapSensorNode',
    'maglev_sensors/accelerometer_node': 'maglev_sensors.accelerometer_node:AccelerometerNode',
    'maglev_sensors/measurement_node': 'maglev_sensors.measurement_node:MeasurementNode',
    'maglev_sensors/barrier_sensor_node': 'maglev_sensors.barrier_sensor_node:BarrierSensorNode',
    'maglev_sensors/hall_sensor_node': 'maglev_sensors.hall_sensor_node:HallSensorNode',
    'maglev_sensors/position_measurement_node': 'maglev_sensors.position_measurement_node:PositionMeasurementNode',
    'maglev_controllers/rlq_node': 'maglev_controllers.rlq_node:RlqNode',
    'maglev_controllers/hinf_node': 'maglev_controllers.hinf_node:HinfNode',
    'maglev_controllers/state_feedback_node': 'maglev_controllers.state_feedback_node:StateFeedbackNode',
    'maglev_controllers/pid_node': 'maglev_controllers.pid_node:PidNode',
    'maglev_controllers/lead_node': 'maglev_controllers.lead_node:LeadNode',
    'maglev_controllers/allocation_node': 'maglev_controllers.allocation_node:AllocationNode',
    'maglev_hardware/serial_driver_node': 'maglev_hardware.serial_driver_node:SerialDriverNode',
}


def node_factory(spec, namespace):
    """A callable building the node described by ``<package>/<executable>:<name>:<params file>``."""
    try:
        executable, name, params_file = spec.split(':', 2)
        module_name, class_name = NODE_CLASSES[executable].split(':')
    except (ValueError, KeyError):
        raise SystemExit(f'container: bad --node {spec!r}; expected <package>/<executable>:<name>:<params>'
                         f' with an executable among {", ".join(sorted(NODE_CLASSES))}') from None
    node_class = getattr(importlib.import_module(module_name), class_name)
    cli_args = ['--ros-args', '-r', f'__node:={name}', '-r', f'__ns:={namespace}',
                '--params-file', params_file, '-p', 'use_sim_time:=true']

    def build():
        return node_class(cli_args=cli_args)
    build.__name__ = name
    return build


def main(argv=None):
    """Console script ``container``."""
    argv = sys.argv[1:] if argv is None else argv
    ros_args = []
    if '--ros-args' in argv:
        index = argv.index('--ros-args')
        argv, ros_args = argv[:index], argv[index:]
    parser = argparse.ArgumentParser(prog='container', description=__doc__.split('\n\n')[0])
    parser.add_argument('--node', action='append', required=True, help='<package>/<executable>:<name>:<params>')
    parser.add_argument('--namespace', default='/maglev')
    args = parser.parse_args(argv)
    factories = [node_factory(spec, args.namespace) for spec in args.node]
    return run_nodes(factories, ['container'] + ros_args, intra_process=True)


if __name__ == '__main__':
    raise SystemExit(main())
