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
from maglev_plant.config import PLANT_PARAMETERS
from maglev_sensors.config import (ACCELEROMETER_PARAMETERS, GAP_SENSOR_PARAMETERS,
                                   MEASUREMENT_PARAMETERS)

from .closed_loop import ClosedLoop

SCENARIO_KEYS = ('name', 'description', 'rig', 'controllers', 'duration_s', 'control_rate_hz',
                 'sensors', 'noise_seed', 'initial', 'references', 'disturbances', 'sensor_faults',
                 'coil_kv', 'metrics', 'timeouts')
RIG_SECTIONS = ('name', 'description', 'extends', 'plant', 'gap_sensors', 'accelerometers', 'measurement')
DOFS = ('heave', 'roll', 'pitch', 'torsion')
GAPS = ('gap_1', 'gap_2', 'gap_3', 'gap_4')
ACCELS = ('accel_1', 'accel_2', 'accel_3', 'accel_4')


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
        merged[key] = dict(_section('rig', merged, key), **_section('rig', rig, key)) \
            if key not in ('name', 'description') else value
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
    ideal = sensors == 'ideal'
    timeouts = known_keys('timeouts', spec.get('timeouts', {}), ('startup_s', 'command_s'))

    controlled = list(ctrl.get('dofs', DOFS))
    methods = {tuple(dofs): method for method, dofs in ALLOCATION_DOFS.items()}
    if tuple(controlled) not in methods:
        raise ConfigError('controllers.dofs', f'must be the non-rigid {list(DOFS)}, the rigid {list(DOFS[:3])} '
                                              f'or the SISO corners {list(GAPS)}')
    initial = known_keys('initial', spec.get('initial', {}), DOFS)
    position = [finite(f'initial.{d}', initial.get(d, 7.5e-3 if d == 'heave' else 0.0)) for d in DOFS]
    references = known_keys('references', spec.get('references', {}), controlled)
    disturbances = known_keys('disturbances', spec.get('disturbances', {}),
                              ('added_mass', 'torque', 'gap_offset'))

    plant = _section('rig', rig, 'plant')
    plant.update(control_rate_hz=rate, duration_s=duration, initial_position=position,
                 dof_names=list(DOFS))
    if 'startup_s' in timeouts:
        plant['startup_timeout_s'] = timeouts['startup_s']
    if 'command_s' in timeouts:
        plant['command_timeout_s'] = timeouts['command_s']
    if 'added_mass' in disturbances:
        times, values = _steps('disturbances.added_mass', disturbances['added_mass'], 'value_kg')
        plant.update({'added_mass.times_s': times, 'added_mass.values_kg': values})
    torques = known_keys('disturbances.torque', disturbances.get('torque', {}), DOFS)
    for dof, steps in torques.items():
        times, values = _steps(f'disturbances.torque.{dof}', steps, 'value')
        plant.update({f'torque.{dof}.times_s': times, f'torque.{dof}.values': values})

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

    controllers = known_keys('controllers.controllers', ctrl.get('controllers', {}), controlled)
    plant_values = resolve(PLANT_PARAMETERS, plant, 'plant_node')
    nodes = [
        NodeLaunch('plant_node', 'maglev_plant', 'plant_node', 'plant', plant_values),
        NodeLaunch('gap_sensor_node', 'maglev_sensors', 'gap_sensor_node', 'gap sensors',
                   resolve(GAP_SENSOR_PARAMETERS, gap_sensors, 'gap_sensor_node')),
        NodeLaunch('accelerometer_node', 'maglev_sensors', 'accelerometer_node', 'accelerometers',
                   resolve(ACCELEROMETER_PARAMETERS, accelerometers, 'accelerometer_node')),
        NodeLaunch('measurement_node', 'maglev_sensors', 'measurement_node', 'measurement',
                   resolve(MEASUREMENT_PARAMETERS, measurement, 'measurement_node')),
    ]
    # Start in equilibrium: each reference at the initial position (a corner's at its
    # initial sensor gap), the integrators holding the weight (a corner a quarter of it).
    weight = plant_values['mass'] * plant_values['gravity']
    sensors = four_corner_geometry(nodes[3].parameters['sensor_lateral'],
                                   nodes[3].parameters['sensor_longitudinal'])
    start = dict(zip(DOFS, position))
    start.update({gap: sum(g * q for g, q in zip(row, position)) for gap, row in zip(GAPS, sensors)})
    for dof in controlled:
        if dof not in controllers:
            raise ConfigError(f'controllers.controllers.{dof}', f'is required: the set controls {controlled}')
        values = _section('controllers.controllers', controllers, dof)
        kind = choice(f'controllers.controllers.{dof}.type', values.pop('type', 'rlq'), tuple(CONTROLLER_TYPES))
        executable, parameters, _ = CONTROLLER_TYPES[kind]
        times, steps, ramps = _steps(f'references.{dof}', references.get(dof, []), 'value', ramps=True)
        effort = weight if dof == 'heave' else weight / 4 if dof in GAPS else 0.0
        values.update({'dof': dof, 'control_rate_hz': rate, 'reference': start[dof],
                       'initial_effort': effort, 'reference_steps.times_s': times,
                       'reference_steps.values': steps, 'reference_steps.ramps_s': ramps})
        if dof == 'heave' or dof in GAPS:
            for j, value in enumerate(steps):
                in_range(f'references.{dof}[{j}].value', value, plant_values['min_gap'],
                         plant_values['rest_gap'], unit='m (between the mechanical stops)')
        name = f'{dof}_{kind}'
        nodes.append(NodeLaunch(name, 'maglev_controllers', executable, f'{dof} controller',
                                resolve(parameters, values, name), dof=dof))
    allocation = _section('controllers', ctrl, 'allocation')
    expected = methods[tuple(controlled)]
    allocation['method'] = choice('controllers.allocation.type', allocation.pop('type', expected), (expected,))
    allocation['dofs'] = controlled
    nodes.append(NodeLaunch('allocation_node', 'maglev_controllers', 'allocation_node', 'allocation',
                            resolve(ALLOCATION_PARAMETERS, allocation, 'allocation_node')))

    metrics = known_keys('metrics', spec.get('metrics', {}), ('reference_step', 'disturbance', 'rms'))
    _check_metrics(metrics, duration)
    plan = GraphPlan(scenario=spec.get('name', os.path.splitext(os.path.basename(path))[0]),
                     rig=rig.get('name', spec['rig']), controller=ctrl.get('name', spec['controllers']),
                     duration_s=duration, control_rate_hz=rate, nodes=nodes, metrics=metrics,
                     dofs=list(DOFS), controlled=controlled)
    # Build every stage once, as the nodes will: cross-field checks (gaps inside
    # the stops, list lengths against the DOFs) fail here, before any process starts.
    ClosedLoop(plan)
    return plan


def _check_metrics(metrics, duration):
    signals = DOFS + GAPS
    for key in ('reference_step', 'disturbance'):
        if key in metrics:
            entry = known_keys(f'metrics.{key}', metrics[key], ('signal', 'time_s', 'until_s'))
            choice(f'metrics.{key}.signal', entry.get('signal'), signals)
            start = in_range(f'metrics.{key}.time_s', entry.get('time_s'), 0.0, duration, unit='s')
            if 'until_s' in entry:
                in_range(f'metrics.{key}.until_s', entry['until_s'], start, duration, low_open=True, unit='s')
    if 'rms' in metrics:
        entry = known_keys('metrics.rms', metrics['rms'], ('time_s', 'period_s', 'points'))
        in_range('metrics.rms.time_s', entry.get('time_s'), 0.0, duration, unit='s')
        positive('metrics.rms.period_s', entry.get('period_s', 8.2e-3), 's')
        points = entry.get('points', 500)
        if isinstance(points, bool) or not isinstance(points, int) or points < 1:
            raise ConfigError('metrics.rms.points', f'{points!r} must be a positive integer')
