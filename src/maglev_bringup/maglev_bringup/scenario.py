"""Scenario files: load, validate, and compile into one parameter set per node.

A scenario names a rig (``config/rigs/<rig>.yaml``: plant and sensor values)
and a controller set (``config/controllers/<name>.yaml``), and adds the run:
duration, control rate, sensor mode, initial state, reference steps,
disturbances and the metrics to compute.  :func:`compile_scenario` turns it
into a :class:`GraphPlan`: the nodes of the graph in data-flow order, each with
its complete, validated parameter values.  Every value is checked before
anything starts, and errors name the field (``disturbances.added_mass[0].time_s``).
"""

import os
from dataclasses import dataclass, field

import yaml

from maglev_common.parameters import resolve
from maglev_common.validation import (ConfigError, choice, finite, in_range, known_keys, non_negative,
                                      positive, vector)
from maglev_controllers.config import ALLOCATION_DOFS, ALLOCATION_PARAMETERS, CONTROLLER_TYPES
from maglev_plant.body import four_corner_geometry
from maglev_plant.config import (BALL_PLANT_PARAMETERS, BEAM_PLANT_PARAMETERS, PLANT_PARAMETERS, PLATE_DOFS,
                                PLATE_PLANT_PARAMETERS, build_plate_plant)
from maglev_plant.plate import point_geometry
from maglev_sensors.barrier_sensor import barrier_calibration
from maglev_sensors.config import (ACCELEROMETER_PARAMETERS, BARRIER_PARAMETERS, GAP_SENSOR_PARAMETERS,
                                   HALL_PARAMETERS, MEASUREMENT_PARAMETERS, POSITION_MEASUREMENT_PARAMETERS)
from maglev_sensors.hall_sensor import calibration_line

from .closed_loop import ClosedLoop

SCENARIO_KEYS = ('name', 'description', 'rig', 'controllers', 'duration_s', 'control_rate_hz',
                 'sensors', 'noise_seed', 'initial', 'references', 'disturbances', 'sensor_faults',
                 'coil_kv', 'metrics', 'timeouts')
RIG_SECTIONS = ('name', 'description', 'extends', 'kind', 'plant', 'gap_sensors', 'accelerometers',
                'position_sensors', 'measurement')
DOFS = ('heave', 'roll', 'pitch', 'torsion')
GAPS = ('gap_1', 'gap_2', 'gap_3', 'gap_4')
ACCELS = ('accel_1', 'accel_2', 'accel_3', 'accel_4')
GAP_SENSOR_RANGE_M = (2.1e-3, 8.5e-3)   # Annex B calibration range of the vehicle's gap sensors


@dataclass
class NodeLaunch:
    """One node of the graph: where its executable is and its parameter values."""

    name: str
    package: str
    executable: str
    stage: str
    parameters: dict
    dof: str = None     # the coordinate a controller node controls (None: not a controller)


@dataclass
class GraphPlan:
    """A compiled scenario: nodes in data-flow order plus what to measure."""

    scenario: str
    rig: str
    controller: str
    duration_s: float
    control_rate_hz: float
    nodes: list
    metrics: dict = field(default_factory=dict)
    dofs: list = field(default_factory=list)        # measured coordinates (dof_state)
    controlled: list = field(default_factory=list)  # those with a controller (rigid set: no torsion)
    kind: str = 'ems_vehicle'                       # rig kind (RIG_KINDS)
    gaps: list = field(default_factory=list)        # measured gaps (gap_state)
    sensor_geometry: list = field(default_factory=list)   # S: gaps = S q
    gap_range: tuple = (0.0, 1.0)                   # m, the sensors' range (stability check)
    gap_stops: tuple = (0.0, 1.0)                   # m (the beam: rad), a magnet gap's mechanical stops
    sensor_topics: list = field(default_factory=list)     # SensorSample topics of the sensor models
    gap_unit: str = 'mm'                            # display unit of the gaps (the beam's: mrad)

    def node(self, name):
        """The :class:`NodeLaunch` called ``name``."""
        return next(n for n in self.nodes if n.name == name)

    def controller_nodes(self):
        """The controller nodes, in the order of ``controlled``."""
        return [n for n in self.nodes if n.dof is not None]


def config_dir():
    """The repository's ``config/`` (or the installed share/maglev_bringup/config)."""
    here = os.path.dirname(os.path.abspath(__file__))
    for candidate in (os.environ.get('MAGLEV_CONFIG_DIR'),
                      os.path.join(here, '..', '..', '..', 'config'),
                      os.path.join(here, '..', '..', '..', '..', 'share', 'maglev_bringup', 'config')):
        if candidate and os.path.isdir(os.path.join(candidate, 'rigs')):
            return os.path.abspath(candidate)
    raise ConfigError('config', 'cannot find the config/ directory; set MAGLEV_CONFIG_DIR')


def load_yaml(path, field_name):
    """Parse a YAML mapping, with errors that name the file."""
    try:
        with open(path, encoding='utf-8') as stream:
            data = yaml.safe_load(stream)
    except OSError as error:
        raise ConfigError(field_name, f'cannot read {path}: {error.strerror}') from None
    except yaml.YAMLError as error:
        raise ConfigError(field_name, f'{path} is not valid YAML: {error}') from None
    if not isinstance(data, dict):
        raise ConfigError(field_name, f'{path} must contain a mapping')
    return data


def _section(field_name, mapping, key):
    """``mapping[key]`` as a dict ({} if absent or null), or a named error."""
    value = mapping.get(key)
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ConfigError(f'{field_name}.{key}' if field_name else key,
                          f'must be a mapping, got {type(value).__name__}')
    return dict(value)


def _named_config(kind, name):
    if not isinstance(name, str) or not name or '/' in name:
        raise ConfigError(kind, f'{name!r} must be the name of a file in config/{kind}/')
    return load_yaml(os.path.join(config_dir(), kind, f'{name}.yaml'), kind)


def load_rig(name, _seen=()):
    """The rig ``config/rigs/<name>.yaml``; ``extends: <base>`` starts from the base rig
    and replaces the values it names, key by key within each section."""
    if name in _seen:
        raise ConfigError('rig.extends', f'{name!r} extends itself ({" -> ".join(_seen + (name,))})')
    rig = _named_config('rigs', name)
    known_keys('rig', rig, RIG_SECTIONS)
    if 'extends' not in rig:
        return rig
    merged = load_rig(rig.pop('extends'), _seen + (name,))
    for key, value in rig.items():
        merged[key] = value if key in ('name', 'description', 'kind') else \
            {**_section('rig', merged, key), **_section('rig', rig, key)}
    return merged


def _steps(field_name, entries, value_key, ramps=False, check=finite):
    """``(times, values[, ramps])`` from a list of ``{time_s, <value_key>[, ramp_s]}`` steps."""
    if not isinstance(entries, list):
        raise ConfigError(field_name, 'must be a list of {time_s, %s} steps' % value_key)
    times, values, ramp_times = [], [], []
    for i, entry in enumerate(entries):
        where = f'{field_name}[{i}]'
        known_keys(where, entry, ('time_s', value_key) + (('ramp_s',) if ramps else ()))
        for key in ('time_s', value_key):
            if key not in entry:
                raise ConfigError(f'{where}.{key}', 'is required')
        t = non_negative(f'{where}.time_s', entry['time_s'], 's')
        if times and t <= times[-1]:
            raise ConfigError(f'{where}.time_s', 'steps must be in strictly increasing time order')
        times.append(t)
        values.append(check(f'{where}.{value_key}', entry[value_key]))
        ramp_times.append(non_negative(f'{where}.ramp_s', entry.get('ramp_s', 0.0), 's'))
        if i and times[-2] + ramp_times[-2] > t:
            raise ConfigError(f'{field_name}[{i - 1}].ramp_s', 'the ramp must end before the next step starts')
    return (times, values, ramp_times) if ramps else (times, values)


def _fault_kind(field_name, value):
    return choice(field_name, value, ('ok', 'stuck', 'dropout'))


@dataclass
class RigStages:
    """What a rig kind contributes to a plan: its sensing and plant nodes and its coordinates."""

    nodes: list
    dofs: list                  # coordinates on dof_state
    gaps: list                  # gaps on gap_state
    sensor_geometry: list       # S, gaps = S q
    start: dict                 # initial value of every coordinate and gap
    initial_effort: dict        # effort holding the start (equilibrium), per controllable name
    gap_stops: tuple            # (min, max) m: the mechanical stops
    gap_range: tuple            # (min, max) m: the sensors' range, for the stability check
    sensor_topics: list         # SensorSample topics of the sensor models
    allocations: dict           # controlled names (tuple) -> allocation method
    gap_unit: str = 'mm'        # how the gaps are shown: mm (m x 1e3) or mrad (the beam's angle)
    allocation_defaults: dict = field(default_factory=dict)   # allocation values the rig supplies


def _plant_common(plant, common):
    plant.update(control_rate_hz=common['rate'], duration_s=common['duration'])
    timeouts = common['timeouts']
    if 'startup_s' in timeouts:
        plant['startup_timeout_s'] = timeouts['startup_s']
    if 'command_s' in timeouts:
        plant['command_timeout_s'] = timeouts['command_s']


def _plant_disturbances(plant, disturbances, dofs):
    """The added-mass steps and the torque steps per coordinate of ``dofs`` into the plant's values."""
    if 'added_mass' in disturbances:
        times, values = _steps('disturbances.added_mass', disturbances['added_mass'], 'value_kg')
        plant.update({'added_mass.times_s': times, 'added_mass.values_kg': values})
    torques = known_keys('disturbances.torque', disturbances.get('torque', {}), dofs)
    for dof, steps in torques.items():
        times, values = _steps(f'disturbances.torque.{dof}', steps, 'value')
        plant.update({f'torque.{dof}.times_s': times, f'torque.{dof}.values': values})


def _vehicle_stages(spec, rig, common):
    """The EMS vehicle of seed 001: body, gap sensors, accelerometers, measurement (sec. 2-3)."""
    known_keys('rig', rig, ('name', 'description', 'extends', 'kind', 'plant', 'gap_sensors', 'accelerometers',
                            'measurement'))
    rate, ideal, seed = common['rate'], common['ideal'], common['seed']
    initial = known_keys('initial', spec.get('initial', {}), DOFS)
    position = [finite(f'initial.{d}', initial.get(d, 7.5e-3 if d == 'heave' else 0.0)) for d in DOFS]
    disturbances = known_keys('disturbances', spec.get('disturbances', {}), ('added_mass', 'torque', 'gap_offset'))
    plant = _section('rig', rig, 'plant')
    _plant_common(plant, common)
    plant.update(initial_position=position, dof_names=list(DOFS))
    _plant_disturbances(plant, disturbances, DOFS)
    if 'coil_kv' in spec:
        # The plant's true magnet constants; the allocation keeps the controller set's.
        plant['magnet_kv'] = list(vector('coil_kv', spec['coil_kv'], 4, positive, unit='N m^2/V^2'))
    gap_sensors = dict(_section('rig', rig, 'gap_sensors'), ideal=ideal, noise_seed=seed)
    accelerometers = dict(_section('rig', rig, 'accelerometers'), ideal=ideal, noise_seed=seed + 1)
    faults = known_keys('sensor_faults', spec.get('sensor_faults', {}), GAPS + ACCELS)
    for channel, steps in faults.items():
        times, kinds = _steps(f'sensor_faults.{channel}', steps, 'kind', check=_fault_kind)
        target = gap_sensors if channel in GAPS else accelerometers
        target.update({f'fault.{channel}.times_s': times, f'fault.{channel}.kinds': kinds})
    measurement = dict(_section('rig', rig, 'measurement'), control_rate_hz=rate, dof_names=list(DOFS))
    if ideal:
        # The seed's sec. 5.8 simulations feed back exact velocities: integrate the
        # ideal accelerometers without the high-pass.
        measurement['cutoff_rad_s'] = 0.0
    offsets = known_keys('disturbances.gap_offset', disturbances.get('gap_offset', {}), GAPS)
    for gap, steps in offsets.items():
        times, values = _steps(f'disturbances.gap_offset.{gap}', steps, 'value_m')
        measurement.update({f'gap_offset.{gap}.times_s': times, f'gap_offset.{gap}.values_m': values})
    plant_values = resolve(PLANT_PARAMETERS, plant, 'plant_node')
    measurement_values = resolve(MEASUREMENT_PARAMETERS, measurement, 'measurement_node')
    nodes = [
        NodeLaunch('plant_node', 'maglev_plant', 'plant_node', 'plant', plant_values),
        NodeLaunch('gap_sensor_node', 'maglev_sensors', 'gap_sensor_node', 'gap sensors',
                   resolve(GAP_SENSOR_PARAMETERS, gap_sensors, 'gap_sensor_node')),
        NodeLaunch('accelerometer_node', 'maglev_sensors', 'accelerometer_node', 'accelerometers',
                   resolve(ACCELEROMETER_PARAMETERS, accelerometers, 'accelerometer_node')),
        NodeLaunch('measurement_node', 'maglev_sensors', 'measurement_node', 'measurement', measurement_values),
    ]
    sensors = four_corner_geometry(measurement_values['sensor_lateral'], measurement_values['sensor_longitudinal'])
    # Start in equilibrium: each reference at the initial position (a corner's at its
    # initial sensor gap), the integrators holding the weight (a corner a quarter of it).
    start = dict(zip(DOFS, position))
    start.update({gap: sum(g * q for g, q in zip(row, position)) for gap, row in zip(GAPS, sensors)})
    weight = plant_values['mass'] * plant_values['gravity']
    effort = dict({gap: weight / 4 for gap in GAPS}, heave=weight)
    return RigStages(nodes=nodes, dofs=list(DOFS), gaps=list(GAPS), sensor_geometry=[list(r) for r in sensors],
                     start=start, initial_effort=effort,
                     gap_stops=(plant_values['min_gap'], plant_values['rest_gap']),
                     gap_range=GAP_SENSOR_RANGE_M, sensor_topics=['gap_sensors/volts', 'accelerometers/volts'],
                     allocations={tuple(dofs): method for method, dofs in ALLOCATION_DOFS.items()})


def _single_coil_stages(spec, rig, common, dof, plant_launch, sensor_launch, limits):
    """A one-coil rig: plant, one position sensor, position measurement, one coordinate ``dof``.

    ``plant_launch = (executable, parameters)``; ``sensor_launch = (executable,
    parameters, rig section, calibration(values) -> [(slope, offset)])``;
    ``limits(plant values, sensor values) -> (gap stops, sensor range, gap unit)``.
    """
    sections = ('name', 'description', 'extends', 'kind', 'plant', sensor_launch[2], 'measurement')
    known_keys('rig', rig, sections)
    initial = known_keys('initial', spec.get('initial', {}), (dof,))
    disturbances = known_keys('disturbances', spec.get('disturbances', {}),
                              ('added_mass', 'torque') if dof == 'heave' else ('torque',))
    plant = _section('rig', rig, 'plant')
    _plant_common(plant, common)
    if dof in initial:
        plant['initial_position'] = [finite(f'initial.{dof}', initial[dof])]
    _plant_disturbances(plant, disturbances, (dof,))
    for key in ('coil_kv', 'sensor_faults'):
        if key in spec:
            raise ConfigError(key, f'is not available on the {rig.get("kind")} rig')
    executable, parameters, section, calibration = sensor_launch
    sensor = resolve(parameters, dict(_section('rig', rig, section), ideal=common['ideal'],
                                      noise_seed=common['seed']), executable)
    if len(sensor['channel_ids']) != 1:
        raise ConfigError(f'rig.{section}.channel_ids', f'{sensor["channel_ids"]} must name the one sensor')
    # The measurement inverts the sensor's own calibration unless the rig gives another;
    # its rate, channels and coordinate follow from the scenario and the sensor.
    lines = calibration(sensor)
    measurement = {'slopes': [k for k, _ in lines], 'offsets': [c for _, c in lines]}
    own = _section('rig', rig, 'measurement')
    for key in ('control_rate_hz', 'channel_ids', 'dof_names', 'sensor_geometry', 'input_topic'):
        if key in own:
            raise ConfigError(f'rig.measurement.{key}', 'is set by the scenario and the sensor, not by the rig')
    measurement.update(own, control_rate_hz=common['rate'], channel_ids=sensor['channel_ids'], dof_names=[dof],
                       sensor_geometry=[1.0])
    plant_executable, plant_parameters = plant_launch
    plant_values = resolve(plant_parameters, plant, 'plant_node')
    nodes = [
        NodeLaunch('plant_node', 'maglev_plant', plant_executable, 'plant', plant_values),
        NodeLaunch(executable, 'maglev_sensors', executable, 'position sensor', sensor),
        NodeLaunch('position_measurement_node', 'maglev_sensors', 'position_measurement_node', 'measurement',
                   resolve(POSITION_MEASUREMENT_PARAMETERS, measurement, 'position_measurement_node')),
    ]
    start = plant_values['initial_position'][0]
    channel = sensor['channel_ids'][0]
    stops, sensor_range, unit = limits(plant_values, sensor)
    return RigStages(nodes=nodes, dofs=[dof], gaps=[channel], sensor_geometry=[[1.0]],
                     start={dof: start, channel: start}, initial_effort={}, gap_stops=stops,
                     gap_range=sensor_range, sensor_topics=['position_sensors/volts'],
                     allocations={(dof,): 'direct'}, gap_unit=unit)


def _ball_stages(spec, rig, common):
    """The levitated ball of seed 002: ball and coil, light barrier, position measurement."""
    def lines(b):
        return [barrier_calibration(*c) for c in zip(b['window_low'], b['window_height'], b['dark_volts'],
                                                     b['light_volts'])]
    def limits(plant, barrier):
        low, height = barrier['window_low'][0], barrier['window_height'][0]
        return (plant['min_gap'], plant['rest_gap']), (low, low + height), 'mm'
    return _single_coil_stages(spec, rig, common, 'heave', ('ball_plant_node', BALL_PLANT_PARAMETERS),
                               ('barrier_sensor_node', BARRIER_PARAMETERS, 'position_sensors', lines), limits)


def _beam_stages(spec, rig, common):
    """The pivoted beam of seed 000: beam and coil, Hall sensor, position measurement (angle)."""
    def lines(hall):
        slope, offset = calibration_line(hall['calibration_angles'], hall['calibration_volts'])
        if not abs(slope) > 1e-12:
            raise ConfigError('rig.position_sensors.calibration_volts', 'are flat: the angle cannot be read')
        return [(1.0 / slope, -offset / slope)]
    def limits(plant, hall):
        return ((plant['min_angle'], plant['max_angle']),
                (hall['calibration_angles'][0], hall['calibration_angles'][-1]), 'mrad')
    return _single_coil_stages(spec, rig, common, 'pitch', ('beam_plant_node', BEAM_PLANT_PARAMETERS),
                               ('hall_sensor_node', HALL_PARAMETERS, 'position_sensors', lines), limits)


PLATE_GAPS = GAPS[:3]


def _plate_stages(spec, rig, common):
    """The triangular plate of seed 003: plate and three drivers, three light barriers, position
    measurement (point gaps and heave/roll/pitch)."""
    known_keys('rig', rig, ('name', 'description', 'extends', 'kind', 'plant', 'position_sensors', 'measurement'))
    for key in ('coil_kv', 'sensor_faults'):
        if key in spec:
            raise ConfigError(key, f'is not available on the {rig.get("kind")} rig')
    initial = known_keys('initial', spec.get('initial', {}), PLATE_DOFS)
    disturbances = known_keys('disturbances', spec.get('disturbances', {}), ('added_mass', 'torque'))
    plant = _section('rig', rig, 'plant')
    _plant_common(plant, common)
    defaults = resolve(PLATE_PLANT_PARAMETERS, dict(plant), 'plant_node')['initial_position']
    plant['initial_position'] = [finite(f'initial.{d}', initial.get(d, x)) for d, x in zip(PLATE_DOFS, defaults)]
    _plant_disturbances(plant, disturbances, PLATE_DOFS)
    plant_values = resolve(PLATE_PLANT_PARAMETERS, plant, 'plant_node')
    barrier = resolve(BARRIER_PARAMETERS, dict(_section('rig', rig, 'position_sensors'), ideal=common['ideal'],
                                               noise_seed=common['seed']), 'barrier_sensor_node')
    if list(barrier['channel_ids']) != list(PLATE_GAPS):
        raise ConfigError('rig.position_sensors.channel_ids', f'{barrier["channel_ids"]} must be {list(PLATE_GAPS)}')
    windows = list(zip(barrier['window_low'], barrier['window_height'], barrier['dark_volts'],
                       barrier['light_volts']))
    if len(windows) != 3:
        raise ConfigError('rig.position_sensors.window_low', 'needs one entry per barrier (3)')
    lines = [barrier_calibration(*w) for w in windows]
    sensors = point_geometry(plant_values['sensor_radius'], plant_values['sensor_angles_deg'])
    own = _section('rig', rig, 'measurement')
    for key in ('control_rate_hz', 'channel_ids', 'dof_names', 'sensor_geometry', 'input_topic'):
        if key in own:
            raise ConfigError(f'rig.measurement.{key}', 'is set by the scenario and the sensors, not by the rig')
    measurement = dict({'slopes': [k for k, _ in lines], 'offsets': [c for _, c in lines]}, **own,
                       control_rate_hz=common['rate'], channel_ids=list(PLATE_GAPS), dof_names=list(PLATE_DOFS),
                       sensor_geometry=[x for row in sensors for x in row])
    nodes = [
        NodeLaunch('plant_node', 'maglev_plant', 'plate_plant_node', 'plant', plant_values),
        NodeLaunch('barrier_sensor_node', 'maglev_sensors', 'barrier_sensor_node', 'position sensors', barrier),
        NodeLaunch('position_measurement_node', 'maglev_sensors', 'position_measurement_node', 'measurement',
                   resolve(POSITION_MEASUREMENT_PARAMETERS, measurement, 'position_measurement_node')),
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
                     sensor_topics=['position_sensors/volts'],
                     allocations={PLATE_GAPS: 'direct', PLATE_GAPS[:1]: 'direct', PLATE_DOFS: 'exact_inverse'},
                     allocation_defaults={'magnet_geometry': [x for row in magnets for x in row],
                                          'magnet_kv': list(body.p.magnet_kv), 'safe_volts': [0.0] * 3})


#: Rig ``kind`` -> the function that builds its stages.
RIG_KINDS = {'ems_vehicle': _vehicle_stages, 'levitated_ball': _ball_stages, 'pivoted_beam': _beam_stages,
             'triangular_plate': _plate_stages}


def compile_scenario(path):
    """Load ``path`` and return its :class:`GraphPlan` (raises :class:`ConfigError`)."""
    spec = load_yaml(path, 'scenario')
    known_keys('', spec, SCENARIO_KEYS)
    for key in ('rig', 'controllers', 'duration_s'):
        if key not in spec:
            raise ConfigError(key, 'is required')
    rig = load_rig(spec['rig'])
    ctrl = _named_config('controllers', spec['controllers'])
    known_keys('controllers', ctrl, ('name', 'description', 'dofs', 'controllers', 'allocation'))

    duration = positive('duration_s', spec['duration_s'], 's')
    rate = in_range('control_rate_hz', spec.get('control_rate_hz', 1000.0), 1.0, 1e5, unit='Hz')
    sensors = choice('sensors', spec.get('sensors', 'modelled'), ('ideal', 'modelled'))
    seed = spec.get('noise_seed', 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 31 - 1:
        raise ConfigError('noise_seed', f'{seed!r} must be an integer in [0, 2^31 - 2] '
                                        '(the accelerometers use noise_seed + 1)')
    timeouts = known_keys('timeouts', spec.get('timeouts', {}), ('startup_s', 'command_s'))
    kind = choice('rig.kind', rig.get('kind', 'ems_vehicle'), tuple(RIG_KINDS))
    stages = RIG_KINDS[kind](spec, rig, {'rate': rate, 'duration': duration, 'ideal': sensors == 'ideal',
                                         'seed': seed, 'timeouts': timeouts})

    controlled = ctrl.get('dofs', stages.dofs)
    if not isinstance(controlled, list) or not all(isinstance(d, str) for d in controlled):
        raise ConfigError('controllers.dofs', f'{controlled!r} must be a list of coordinate names')
    methods = stages.allocations
    if tuple(controlled) not in methods:
        raise ConfigError('controllers.dofs', f'{controlled} is not a controller set of the {kind} rig; '
                                              f'allowed: {[list(d) for d in methods]}')
    references = known_keys('references', spec.get('references', {}), controlled)
    controllers = known_keys('controllers.controllers', ctrl.get('controllers', {}), controlled)
    nodes = stages.nodes
    for dof in controlled:
        if dof not in controllers:
            raise ConfigError(f'controllers.controllers.{dof}', f'is required: the set controls {controlled}')
        values = _section('controllers.controllers', controllers, dof)
        kind_of = choice(f'controllers.controllers.{dof}.type', values.pop('type', 'rlq'), tuple(CONTROLLER_TYPES))
        executable, parameters, _ = CONTROLLER_TYPES[kind_of]
        times, steps, ramps = _steps(f'references.{dof}', references.get(dof, []), 'value', ramps=True)
        values.update({'dof': dof, 'control_rate_hz': rate, 'reference': stages.start[dof],
                       'reference_steps.times_s': times, 'reference_steps.values': steps,
                       'reference_steps.ramps_s': ramps})
        if any(p.name == 'initial_effort' for p in parameters):
            values['initial_effort'] = stages.initial_effort.get(dof, 0.0)
        if dof == stages.dofs[0] or dof in stages.gaps:   # a gap (the beam: its angle)
            for j, value in enumerate(steps):
                in_range(f'references.{dof}[{j}].value', value, *stages.gap_stops,
                         unit='(between the mechanical stops)')
        name = f'{dof}_{kind_of}'
        nodes.append(NodeLaunch(name, 'maglev_controllers', executable, f'{dof} controller',
                                resolve(parameters, values, name), dof=dof))
    allocation = _section('controllers', ctrl, 'allocation')
    expected = methods[tuple(controlled)]
    allocation['method'] = choice('controllers.allocation.type', allocation.pop('type', expected), (expected,))
    allocation['dofs'] = controlled
    allocation.setdefault('gap_names', list(stages.gaps))
    for key, value in stages.allocation_defaults.items():
        allocation.setdefault(key, value)
    nodes.append(NodeLaunch('allocation_node', 'maglev_controllers', 'allocation_node', 'allocation',
                            resolve(ALLOCATION_PARAMETERS, allocation, 'allocation_node')))

    metrics = known_keys('metrics', spec.get('metrics', {}), ('reference_step', 'disturbance', 'rms'))
    _check_metrics(metrics, duration, stages.dofs + stages.gaps)
    plan = GraphPlan(scenario=spec.get('name', os.path.splitext(os.path.basename(path))[0]),
                     rig=rig.get('name', spec['rig']), controller=ctrl.get('name', spec['controllers']),
                     duration_s=duration, control_rate_hz=rate, nodes=nodes, metrics=metrics,
                     dofs=stages.dofs, controlled=controlled, kind=kind, gaps=stages.gaps,
                     sensor_geometry=stages.sensor_geometry, gap_range=stages.gap_range,
                     sensor_topics=stages.sensor_topics, gap_unit=stages.gap_unit, gap_stops=stages.gap_stops)
    # Build every stage once, as the nodes will: cross-field checks (gaps inside
    # the stops, list lengths against the DOFs) fail here, before any process starts.
    ClosedLoop(plan)
    return plan


def _check_metrics(metrics, duration, signals):
    for key in ('reference_step', 'disturbance'):
        if key in metrics:
            entry = known_keys(f'metrics.{key}', metrics[key], ('signal', 'time_s', 'until_s') +
                               (('rise_limits',) if key == 'reference_step' else ()))
            choice(f'metrics.{key}.signal', entry.get('signal'), signals)
            start = in_range(f'metrics.{key}.time_s', entry.get('time_s'), 0.0, duration, unit='s')
            if 'until_s' in entry:
                in_range(f'metrics.{key}.until_s', entry['until_s'], start, duration, low_open=True, unit='s')
            if 'rise_limits' in entry:
                low, high = vector(f'metrics.{key}.rise_limits', entry['rise_limits'], 2, in_range, low=0.0,
                                   high=1.0)
                if low >= high:
                    raise ConfigError(f'metrics.{key}.rise_limits', f'[{low:g}, {high:g}] must rise (e.g. [0.1, 0.9])')
    if 'rms' in metrics:
        entry = known_keys('metrics.rms', metrics['rms'], ('time_s', 'period_s', 'points'))
        in_range('metrics.rms.time_s', entry.get('time_s'), 0.0, duration, unit='s')
        positive('metrics.rms.period_s', entry.get('period_s', 8.2e-3), 's')
        points = entry.get('points', 500)
        if isinstance(points, bool) or not isinstance(points, int) or points < 1:
            raise ConfigError('metrics.rms.points', f'{points!r} must be a positive integer')
