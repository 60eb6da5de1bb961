"""The pivoted beam of seed 000: beam and coil, the A1308 Hall sensor, the position measurement (angle)."""

from maglev_bringup.compile.plan import RigKind
from maglev_common.validation import ConfigError
from maglev_plant.config import BEAM_PLANT_PARAMETERS, build_beam_plant
from maglev_sensors.config import HALL_PARAMETERS, build_hall
from maglev_sensors.hall_sensor import calibration_line

from .single_coil import SECTIONS, SingleCoilRig, single_coil_models, single_coil_stages


def _calibration(hall):
    slope, offset = calibration_line(hall['calibration_angles'], hall['calibration_volts'])
    if not abs(slope) > 1e-12:
        raise ConfigError('rig.position_sensors.calibration_volts', 'are flat: the angle cannot be read')
    return [(1.0 / slope, -offset / slope)]


def _limits(plant, hall):
    return ((plant['min_angle'], plant['max_angle']),
            (hall['calibration_angles'][0], hall['calibration_angles'][-1]), 'mrad')


PARTS = SingleCoilRig(
    dof='pitch',
    plant=('beam_plant_node', 'maglev_plant.plant_node:BeamPlantNode', BEAM_PLANT_PARAMETERS),
    sensor=('hall_sensor_node', 'maglev_sensors.hall_sensor_node:HallSensorNode', HALL_PARAMETERS),
    calibration=_calibration, limits=_limits, build_plant=build_beam_plant, build_sensor=build_hall,
    sensor_truth=lambda hall, t, truth: hall.measure(truth.sensor_gaps, t, truth.coil_currents))

RIG_KIND = RigKind('pivoted_beam', SECTIONS,
                   lambda spec, rig, settings: single_coil_stages('pivoted_beam', spec, rig, settings, PARTS),
                   lambda plan: single_coil_models(plan, PARTS))
