"""What the one-coil rigs share (the ball of seed 002, the beam of seed 000).

A plant with one coil, one position sensor on ``position_sensors/volts`` and
``position_measurement_node``, which inverts the sensor's calibration line
unless the rig gives another; one coordinate, allocated ``direct``.
"""

from dataclasses import dataclass
from typing import Callable

from maglev_bringup.compile.plan import NodeLaunch, RigModels, RigStages, Role, SensorStage
from maglev_bringup.compile.scenario_fields import plant_disturbances, plant_run_values, refuse, rig_sections, section
from maglev_common.parameters import resolve
from maglev_common.topics import GAP_STATE, POSITION_SENSOR_VOLTS, TRUTH
from maglev_common.validation import ConfigError, finite, known_keys
from maglev_sensors.config import POSITION_MEASUREMENT_PARAMETERS, build_position_measurement

SECTIONS = ('plant', 'position_sensors', 'measurement')
#: Measurement values a rig file may not set: they follow from the scenario and the sensors.
DERIVED_MEASUREMENT_KEYS = ('control_rate_hz', 'channel_ids', 'dof_names', 'sensor_geometry', 'input_topic')


@dataclass(frozen=True)
class SingleCoilRig:
    """The parts that differ between the one-coil rigs.

    ``plant`` and ``sensor`` are ``(executable, plugin, parameter specs)`` of the plant
    and the sensor node (both in their rig packages); ``calibration(sensor values) ->
    [(slope, offset)]`` is the line the measurement inverts; ``limits(plant values,
    sensor values) -> (gap stops, sensor range, gap unit)``.
    """

    dof: str
    plant: tuple
    sensor: tuple
    calibration: Callable
    limits: Callable
    build_plant: Callable
    build_sensor: Callable
    sensor_truth: Callable     # sensor_truth(model, t, truth) -> volts


def measurement_values(rig, settings, lines, channel_ids, dof_names, geometry):
    """position_measurement_node values: the rig's own, then the calibration lines, rate and channels."""
    own = section('rig', rig, 'measurement')
    for key in DERIVED_MEASUREMENT_KEYS:
        if key in own:
            raise ConfigError(f'rig.measurement.{key}', 'is set by the scenario and the sensors, not by the rig')
    values = dict({'slopes': [k for k, _ in lines], 'offsets': [c for _, c in lines]}, **own,
                  control_rate_hz=settings.rate_hz, channel_ids=list(channel_ids), dof_names=list(dof_names),
                  sensor_geometry=geometry)
    return resolve(POSITION_MEASUREMENT_PARAMETERS, values, 'position_measurement_node')


def measurement_launch(values):
    """The position measurement's :class:`~maglev_bringup.compile.plan.NodeLaunch`."""
    return NodeLaunch(name='position_measurement_node', role=Role.MEASUREMENT,
                      plugin='maglev_sensors.position_measurement_node:PositionMeasurementNode', parameters=values,
                      topic=GAP_STATE, stage='measurement', package='maglev_sensors',
                      executable='position_measurement_node')


def single_coil_stages(kind, spec, rig, settings, parts):
    """The :class:`~maglev_bringup.compile.plan.RigStages` of a one-coil rig of ``kind`` (a :class:`SingleCoilRig`)."""
    dof = parts.dof
    rig_sections(rig, SECTIONS)
    initial = known_keys('initial', spec.get('initial', {}), (dof,))
    disturbances = known_keys('disturbances', spec.get('disturbances', {}),
                              ('added_mass', 'torque') if dof == 'heave' else ('torque',))
    plant = section('rig', rig, 'plant')
    plant_run_values(plant, settings)
    if dof in initial:
        plant['initial_position'] = [finite(f'initial.{dof}', initial[dof])]
    plant_disturbances(plant, disturbances, (dof,))
    refuse(spec, ('coil_kv', 'sensor_faults'), kind)
    executable, plugin, parameters = parts.sensor
    sensor = resolve(parameters, dict(section('rig', rig, 'position_sensors'), ideal=settings.ideal,
                                      noise_seed=settings.noise_seed), executable)
    if len(sensor['channel_ids']) != 1:
        raise ConfigError('rig.position_sensors.channel_ids', f'{sensor["channel_ids"]} must name the one sensor')
    channel = sensor['channel_ids'][0]
    measurement = measurement_values(rig, settings, parts.calibration(sensor), [channel], [dof], [1.0])
    plant_executable, plant_plugin, plant_parameters = parts.plant
    plant_values = resolve(plant_parameters, plant, 'plant_node')
    nodes = [
        NodeLaunch(name='plant_node', role=Role.PLANT, plugin=plant_plugin, parameters=plant_values, topic=TRUTH,
                   stage='plant', package='maglev_plant', executable=plant_executable),
        NodeLaunch(name=executable, role=Role.SENSOR, plugin=plugin, parameters=sensor, topic=POSITION_SENSOR_VOLTS,
                   stage='position sensor', package='maglev_sensors', executable=executable),
        measurement_launch(measurement),
    ]
    start = plant_values['initial_position'][0]
    stops, sensor_range, unit = parts.limits(plant_values, sensor)
    return RigStages(nodes=nodes, dofs=[dof], gaps=[channel], sensor_geometry=[[1.0]],
                     start={dof: start, channel: start}, initial_effort={}, gap_stops=stops,
                     gap_range=sensor_range, allocations={(dof,): 'direct'}, gap_unit=unit)


def position_sensor_models(plan, build_plant, build_sensor, measure):
    """The :class:`~maglev_bringup.compile.plan.RigModels` of a rig with one position-sensor node and the
    position measurement: the plant ``build_plant(values)``, the sensor ``build_sensor(values)`` read
    as ``measure(sensor, t, truth) -> volts``, the measurement of ``position_measurement_node``."""
    sensor_node = plan.role(Role.SENSOR)[0].parameters
    sensor = build_sensor(sensor_node)
    position = build_position_measurement(plan.role(Role.MEASUREMENT)[0].parameters)
    return RigModels(plant=build_plant(plan.plant().parameters),
                     sensors=[SensorStage(list(sensor_node['channel_ids']),
                                          lambda t, truth: measure(sensor, t, truth), sensor)],
                     process=lambda t, volts: position.update(volts[0]), measurement=position)


def single_coil_models(plan, parts):
    """The :class:`~maglev_bringup.compile.plan.RigModels` of a one-coil rig."""
    return position_sensor_models(plan, parts.build_plant, parts.build_sensor, parts.sensor_truth)
