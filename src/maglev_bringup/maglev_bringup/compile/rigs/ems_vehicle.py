"""The EMS vehicle of seed 001: body and four magnets, gap sensors, accelerometers, measurement.

Nodes: ``plant_node`` (:mod:`maglev_plant.body`), ``gap_sensor_node`` and
``accelerometer_node`` (Annex A/B sensors), ``measurement_node`` (heave, roll,
pitch, torsion from the gaps and the high-pass integrated accelerations, sec. 2-3).
The scenario may set ``coil_kv`` (the plant's true magnet constants) and
``sensor_faults`` per channel.
"""

from maglev_bringup.compile.plan import NodeLaunch, RigKind, RigModels, RigStages, Role, SensorStage
from maglev_bringup.compile.scenario_fields import (fault_kind, plant_disturbances, plant_run_values, rig_sections,
                                                    section, steps)
from maglev_common.coordinates import CORNER_ACCELS, CORNER_GAPS, VEHICLE_DOFS, four_corner_geometry
from maglev_common.parameters import resolve
from maglev_common.topics import ACCELEROMETER_VOLTS, GAP_SENSOR_VOLTS, GAP_STATE, TRUTH
from maglev_common.validation import finite, known_keys, positive, vector
from maglev_controllers.config import ALLOCATION_DOFS
from maglev_plant.config import PLANT_PARAMETERS, build_plant
from maglev_sensors.config import (ACCELEROMETER_PARAMETERS, GAP_SENSOR_PARAMETERS, MEASUREMENT_PARAMETERS,
                                   build_accelerometers, build_gap_sensors, build_measurement)

SECTIONS = ('plant', 'gap_sensors', 'accelerometers', 'measurement')
GAP_SENSOR_RANGE_M = (2.1e-3, 8.5e-3)   # Annex B calibration range of the vehicle's gap sensors
NOMINAL_HEAVE_M = 7.5e-3                # the operating gap (sec. 5.8), the default initial heave


def stages(spec, rig, settings):
    """The vehicle's :class:`~maglev_bringup.compile.plan.RigStages`."""
    rig_sections(rig, SECTIONS)
    initial = known_keys('initial', spec.get('initial', {}), VEHICLE_DOFS)
    position = [finite(f'initial.{d}', initial.get(d, NOMINAL_HEAVE_M if d == 'heave' else 0.0))
                for d in VEHICLE_DOFS]
    disturbances = known_keys('disturbances', spec.get('disturbances', {}), ('added_mass', 'torque', 'gap_offset'))
    plant = section('rig', rig, 'plant')
    plant_run_values(plant, settings)
    plant.update(initial_position=position, dof_names=list(VEHICLE_DOFS))
    plant_disturbances(plant, disturbances, VEHICLE_DOFS)
    if 'coil_kv' in spec:
        # The plant's true magnet constants; the allocation keeps the controller set's.
        plant['magnet_kv'] = list(vector('coil_kv', spec['coil_kv'], 4, positive, unit='N m^2/V^2'))
    gap_sensors = dict(section('rig', rig, 'gap_sensors'), ideal=settings.ideal, noise_seed=settings.noise_seed)
    accelerometers = dict(section('rig', rig, 'accelerometers'), ideal=settings.ideal,
                          noise_seed=settings.noise_seed + 1)
    faults = known_keys('sensor_faults', spec.get('sensor_faults', {}), CORNER_GAPS + CORNER_ACCELS)
    for channel, entries in faults.items():
        times, kinds = steps(f'sensor_faults.{channel}', entries, 'kind', check=fault_kind)
        target = gap_sensors if channel in CORNER_GAPS else accelerometers
        target.update({f'fault.{channel}.times_s': times, f'fault.{channel}.kinds': kinds})
    measurement = dict(section('rig', rig, 'measurement'), control_rate_hz=settings.rate_hz,
                       dof_names=list(VEHICLE_DOFS))
    if settings.ideal:
        # The seed's sec. 5.8 simulations feed back exact velocities: integrate the
        # ideal accelerometers without the high-pass.
        measurement['cutoff_rad_s'] = 0.0
        # A noise-free reading repeats itself whenever the body is still: no frozen-channel evidence.
        measurement['frozen_samples'] = 0
    offsets = known_keys('disturbances.gap_offset', disturbances.get('gap_offset', {}), CORNER_GAPS)
    for gap, entries in offsets.items():
        times, values = steps(f'disturbances.gap_offset.{gap}', entries, 'value_m')
        measurement.update({f'gap_offset.{gap}.times_s': times, f'gap_offset.{gap}.values_m': values})
    plant_values = resolve(PLANT_PARAMETERS, plant, 'plant_node')
    measurement_values = resolve(MEASUREMENT_PARAMETERS, measurement, 'measurement_node')
    nodes = [
        NodeLaunch(name='plant_node', role=Role.PLANT, plugin='maglev_plant.plant_node:PlantNode',
                   parameters=plant_values, topic=TRUTH, stage='plant', package='maglev_plant',
                   executable='plant_node'),
        NodeLaunch(name='gap_sensor_node', role=Role.SENSOR, plugin='maglev_sensors.gap_sensor_node:GapSensorNode',
                   parameters=resolve(GAP_SENSOR_PARAMETERS, gap_sensors, 'gap_sensor_node'), topic=GAP_SENSOR_VOLTS,
                   stage='gap sensors', package='maglev_sensors', executable='gap_sensor_node'),
        NodeLaunch(name='accelerometer_node', role=Role.SENSOR,
                   plugin='maglev_sensors.accelerometer_node:AccelerometerNode',
                   parameters=resolve(ACCELEROMETER_PARAMETERS, accelerometers, 'accelerometer_node'),
                   topic=ACCELEROMETER_VOLTS, stage='accelerometers', package='maglev_sensors',
                   executable='accelerometer_node'),
        NodeLaunch(name='measurement_node', role=Role.MEASUREMENT,
                   plugin='maglev_sensors.measurement_node:MeasurementNode', parameters=measurement_values,
                   topic=GAP_STATE, stage='measurement', package='maglev_sensors', executable='measurement_node'),
    ]
    sensors = four_corner_geometry(measurement_values['sensor_lateral'], measurement_values['sensor_longitudinal'])
    # Start in equilibrium: each reference at the initial position (a corner's at its
    # initial sensor gap), the integrators holding the weight (a corner a quarter of it).
    start = dict(zip(VEHICLE_DOFS, position))
    start.update({gap: sum(g * q for g, q in zip(row, position)) for gap, row in zip(CORNER_GAPS, sensors)})
    weight = plant_values['mass'] * plant_values['gravity']
    effort = dict({gap: weight / 4 for gap in CORNER_GAPS}, heave=weight)
    return RigStages(nodes=nodes, dofs=list(VEHICLE_DOFS), gaps=list(CORNER_GAPS),
                     sensor_geometry=[list(r) for r in sensors], start=start, initial_effort=effort,
                     gap_stops=(plant_values['min_gap'], plant_values['rest_gap']), gap_range=GAP_SENSOR_RANGE_M,
                     allocations={tuple(dofs): method for method, dofs in ALLOCATION_DOFS.items()})


def models(plan):
    """The vehicle's :class:`~maglev_bringup.compile.plan.RigModels`."""
    plant, gap_node, accel_node, measurement_node = (plan.node(n).parameters for n in (
        'plant_node', 'gap_sensor_node', 'accelerometer_node', 'measurement_node'))
    gaps = build_gap_sensors(gap_node)
    accels = build_accelerometers(accel_node)
    measurement = build_measurement(measurement_node)
    return RigModels(
        plant=build_plant(plant),
        sensors=[SensorStage(list(gap_node['channel_ids']), lambda t, truth: gaps.measure(truth.sensor_gaps, t),
                             gaps),
                 SensorStage(list(accel_node['channel_ids']),
                             lambda t, truth: accels.measure(truth.sensor_accelerations, t), accels)],
        process=lambda t, volts: measurement.update(t, *volts), measurement=measurement)


RIG_KIND = RigKind('ems_vehicle', SECTIONS, stages, models)
