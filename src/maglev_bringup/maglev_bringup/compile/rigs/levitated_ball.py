"""The levitated ball of seed 002: ball and coil, a light barrier, the position measurement."""

from maglev_bringup.compile.plan import RigKind
from maglev_plant.config import BALL_PLANT_PARAMETERS, build_ball_plant
from maglev_sensors.barrier_sensor import barrier_calibration
from maglev_sensors.config import BARRIER_PARAMETERS, build_barriers

from .single_coil import SECTIONS, SingleCoilRig, single_coil_models, single_coil_stages


def _calibration(barrier):
    return [barrier_calibration(*c) for c in zip(barrier['window_low'], barrier['window_height'],
                                                 barrier['dark_volts'], barrier['light_volts'])]


def _limits(plant, barrier):
    low, height = barrier['window_low'][0], barrier['window_height'][0]
    return (plant['min_gap'], plant['rest_gap']), (low, low + height), 'mm'


PARTS = SingleCoilRig(
    dof='heave',
    plant=('ball_plant_node', 'maglev_plant.plant_node:BallPlantNode', BALL_PLANT_PARAMETERS),
    sensor=('barrier_sensor_node', 'maglev_sensors.barrier_sensor_node:BarrierSensorNode', BARRIER_PARAMETERS),
    calibration=_calibration, limits=_limits, build_plant=build_ball_plant, build_sensor=build_barriers,
    sensor_truth=lambda barriers, t, truth: barriers.measure(truth.sensor_gaps, t))

RIG_KIND = RigKind('levitated_ball', SECTIONS,
                   lambda spec, rig, settings: single_coil_stages('levitated_ball', spec, rig, settings, PARTS),
                   lambda plan: single_coil_models(plan, PARTS))
