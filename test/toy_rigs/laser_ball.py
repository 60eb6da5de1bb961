"""A rig kind of its own: seed 002's levitated ball read by an ideal laser triangulation sensor.

Everything a new kind needs, in one module (docs/extending.md walks through it):
the sensor model (a pure class), its node (a thin
:class:`~maglev_sensors.sensor_node.SensorModelNode`), the kind's stages (the
nodes of its plant, sensor and measurement with their parameter values) and
models (the same objects for the no-ROS loop), and ``RIG_KIND``.  The plant is
the built-in ball (``maglev_plant``'s ``ball_plant_node``); the measurement
inverts the laser's line.  A rig file selects it with ``kind: toy_rigs.laser_ball``.

Sensor: ``U = offset + k x`` (V; ``x`` the gap, m, down +), exact, no noise.
"""

from maglev_bringup.compile.plan import NodeLaunch, RigKind, RigStages, Role
from maglev_bringup.compile.rigs.single_coil import measurement_launch, measurement_values, position_sensor_models
from maglev_bringup.compile.scenario_fields import plant_run_values, refuse, rig_sections, section
from maglev_common.parameters import ParameterSpec as P, resolve
from maglev_common.topics import POSITION_SENSOR_VOLTS, TRUTH
from maglev_common.validation import ConfigError, finite, known_keys
from maglev_plant.config import BALL_PLANT_PARAMETERS, build_ball_plant
from maglev_sensors.sensor_node import SensorModelNode

LASER_PARAMETERS = [
    P('channel_ids', ['gap_1'], 'the sensor\'s channel id (the gap it measures)'),
    P('volts_per_m', 300.0, 'k: sensitivity', 'V/m', 1.0, 1e6),
    P('offset_volts', 0.5, 'output at zero gap', 'V', -10.0, 10.0),
]


class LaserGapSensor:
    """``volts = offset + k * gap`` for each gap (m -> V)."""

    def __init__(self, volts_per_m, offset_volts):
        self.volts_per_m = volts_per_m
        self.offset_volts = offset_volts

    def measure(self, gaps, t=0.0):
        """Output voltages (V) for the true gaps (m) at ``t`` (s, unused: the sensor is static)."""
        return [self.offset_volts + self.volts_per_m * float(g) for g in gaps]


def build_laser(values):
    """A :class:`LaserGapSensor` from validated laser_gap_sensor_node values."""
    if len(values['channel_ids']) != 1:
        raise ConfigError('laser_gap_sensor_node.channel_ids', 'must name the one sensor')
    return LaserGapSensor(values['volts_per_m'], values['offset_volts'])


class LaserGapSensorNode(SensorModelNode):
    """truth (sensor gaps) in, ``position_sensors/volts`` out."""

    def __init__(self, **node_options):
        super().__init__('laser_gap_sensor_node', LASER_PARAMETERS, build_laser, 'sensor_gaps', POSITION_SENSOR_VOLTS,
                         **node_options)


def stages(spec, rig, settings):
    """The kind's nodes and coordinates (see :class:`~maglev_bringup.compile.plan.RigKind`)."""
    rig_sections(rig, ('plant', 'laser', 'measurement'))
    refuse(spec, ('coil_kv', 'sensor_faults', 'disturbances'), 'toy_rigs.laser_ball')
    initial = known_keys('initial', spec.get('initial', {}), ('heave',))
    plant = section('rig', rig, 'plant')
    plant_run_values(plant, settings)
    if 'heave' in initial:
        plant['initial_position'] = [finite('initial.heave', initial['heave'])]
    plant_values = resolve(BALL_PLANT_PARAMETERS, plant, 'plant_node')
    laser = resolve(LASER_PARAMETERS, section('rig', rig, 'laser'), 'laser_gap_sensor_node')
    k, offset = laser['volts_per_m'], laser['offset_volts']
    channel = laser['channel_ids'][0]
    measurement = measurement_values(rig, settings, [(1.0 / k, -offset / k)], [channel], ['heave'], [1.0])
    nodes = [
        NodeLaunch(name='plant_node', role=Role.PLANT, plugin='maglev_plant.plant_node:BallPlantNode',
                   parameters=plant_values, topic=TRUTH, stage='plant', package='maglev_plant',
                   executable='ball_plant_node'),
        # No installed executable: the runner starts it in a container of its own.
        NodeLaunch(name='laser_gap_sensor_node', role=Role.SENSOR, plugin=f'{__name__}:LaserGapSensorNode',
                   parameters=laser, topic=POSITION_SENSOR_VOLTS, stage='laser gap sensor'),
        measurement_launch(measurement),
    ]
    start = plant_values['initial_position'][0]
    stops = (plant_values['min_gap'], plant_values['rest_gap'])
    return RigStages(nodes=nodes, dofs=['heave'], gaps=[channel], sensor_geometry=[[1.0]],
                     start={'heave': start, channel: start}, initial_effort={}, gap_stops=stops,
                     gap_range=stops, allocations={('heave',): 'direct'})


def models(plan):
    """The plant, the laser and the measurement as plain objects (the no-ROS loop's)."""
    return position_sensor_models(plan, build_ball_plant, build_laser,
                                  lambda laser, t, truth: laser.measure(truth.sensor_gaps, t))


RIG_KIND = RigKind('toy_rigs.laser_ball', ('plant', 'laser', 'measurement'), stages, models)
