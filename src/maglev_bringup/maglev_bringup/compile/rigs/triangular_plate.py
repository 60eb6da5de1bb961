"""The triangular plate of seed 003: plate and three drivers, three light barriers, position measurement.

The measurement gives the three point gaps and heave, roll, pitch (``q = T^-1 g``);
the controller set is either the three point loops (allocation ``direct``), one
point alone, or heave/roll/pitch (allocation ``exact_inverse`` with the plate's
geometry, the decoupling that seed 003 lacked).
"""

from maglev_bringup.compile.plan import NodeLaunch, RigKind, RigStages, Role
from maglev_bringup.compile.scenario_fields import plant_disturbances, plant_run_values, refuse, rig_sections, section
from maglev_common.coordinates import CORNER_GAPS
from maglev_common.parameters import resolve
from maglev_common.topics import POSITION_SENSOR_VOLTS, TRUTH
from maglev_common.validation import ConfigError, finite, known_keys
from maglev_plant.config import PLATE_DOFS, PLATE_PLANT_PARAMETERS, build_plate_plant
from maglev_plant.plate import point_geometry
from maglev_sensors.barrier_sensor import barrier_calibration
from maglev_sensors.config import BARRIER_PARAMETERS, build_barriers

from .single_coil import SECTIONS, measurement_launch, measurement_values, position_sensor_models

PLATE_GAPS = CORNER_GAPS[:3]


def stages(spec, rig, settings):
    """The plate's :class:`~maglev_bringup.compile.plan.RigStages`."""
    rig_sections(rig, SECTIONS)
    refuse(spec, ('coil_kv', 'sensor_faults'), 'triangular_plate')
    initial = known_keys('initial', spec.get('initial', {}), PLATE_DOFS)
    disturbances = known_keys('disturbances', spec.get('disturbances', {}), ('added_mass', 'torque'))
    plant = section('rig', rig, 'plant')
    plant_run_values(plant, settings)
    defaults = resolve(PLATE_PLANT_PARAMETERS, dict(plant), 'plant_node')['initial_position']
    plant['initial_position'] = [finite(f'initial.{d}', initial.get(d, x)) for d, x in zip(PLATE_DOFS, defaults)]
    plant_disturbances(plant, disturbances, PLATE_DOFS)
    plant_values = resolve(PLATE_PLANT_PARAMETERS, plant, 'plant_node')
    barrier = resolve(BARRIER_PARAMETERS, dict(section('rig', rig, 'position_sensors'), ideal=settings.ideal,
                                               noise_seed=settings.noise_seed), 'barrier_sensor_node')
    if list(barrier['channel_ids']) != list(PLATE_GAPS):
        raise ConfigError('rig.position_sensors.channel_ids', f'{barrier["channel_ids"]} must be {list(PLATE_GAPS)}')
    windows = list(zip(barrier['window_low'], barrier['window_height'], barrier['dark_volts'],
                       barrier['light_volts']))
    if len(windows) != 3:
        raise ConfigError('rig.position_sensors.window_low', 'needs one entry per barrier (3)')
    sensors = point_geometry(plant_values['sensor_radius'], plant_values['sensor_angles_deg'])
    measurement = measurement_values(rig, settings, [barrier_calibration(*w) for w in windows], PLATE_GAPS,
                                     PLATE_DOFS, [x for row in sensors for x in row])
    nodes = [
        NodeLaunch(name='plant_node', role=Role.PLANT, plugin='maglev_plant.plant_node:PlatePlantNode',
                   parameters=plant_values, topic=TRUTH, stage='plant', package='maglev_plant',
                   executable='plate_plant_node'),
        NodeLaunch(name='barrier_sensor_node', role=Role.SENSOR,
                   plugin='maglev_sensors.barrier_sensor_node:BarrierSensorNode', parameters=barrier,
                   topic=POSITION_SENSOR_VOLTS, stage='position sensors', package='maglev_sensors',
                   executable='barrier_sensor_node'),
        measurement_launch(measurement),
    ]
    # Start in equilibrium: references at the initial gaps and coordinates; a point loop's
    # bias is the command that holds its point there, the heave's the weight.
    body = build_plate_plant(plant_values).body
    position = plant_values['initial_position']
    start = dict(zip(PLATE_DOFS, position))
    start.update({gap: sum(g * q for g, q in zip(row, position)) for gap, row in zip(PLATE_GAPS, sensors)})
    effort = dict(zip(PLATE_GAPS, body.coil_volts), heave=plant_values['mass'] * plant_values['gravity'])
    magnets = body.p.magnet_geometry
    return RigStages(nodes=nodes, dofs=list(PLATE_DOFS), gaps=list(PLATE_GAPS),
                     sensor_geometry=[list(r) for r in sensors], start=start, initial_effort=effort,
                     gap_stops=(plant_values['min_gap'], plant_values['rest_gap']),
                     gap_range=(min(w[0] for w in windows), max(w[0] + w[1] for w in windows)),
                     allocations={PLATE_GAPS: 'direct', PLATE_GAPS[:1]: 'direct', PLATE_DOFS: 'exact_inverse'},
                     allocation_defaults={'geometry': 'explicit', 'magnet_geometry': [x for row in magnets for x in row],
                                          'magnet_kv': list(body.p.magnet_kv), 'safe_volts': [0.0] * 3})


def models(plan):
    """The plate's :class:`~maglev_bringup.compile.plan.RigModels`."""
    return position_sensor_models(plan, build_plate_plant, build_barriers,
                                  lambda barriers, t, truth: barriers.measure(truth.sensor_gaps, t))


RIG_KIND = RigKind('triangular_plate', SECTIONS, stages, models)
