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

import yaml

from maglev_common.parameters import resolve
from maglev_common.validation import ConfigError, choice, in_range, known_keys, positive, vector
from maglev_controllers.config import ALLOCATION_PARAMETERS, CONTROLLER_TYPES

from .closed_loop import ClosedLoop
from .metrics import RMS_PERIOD_S, RMS_POINTS
from .plan import GraphPlan, NodeLaunch, Role, RunSettings
from .rigs import DEFAULT_KIND, rig_kind
from .scenario_fields import RIG_HEADER, section, steps

SCENARIO_KEYS = ('name', 'description', 'rig', 'controllers', 'duration_s', 'control_rate_hz',
                 'sensors', 'noise_seed', 'initial', 'references', 'disturbances', 'sensor_faults',
                 'coil_kv', 'metrics', 'timeouts')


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
    if 'extends' not in rig:
        return rig
    merged = load_rig(rig.pop('extends'), _seen + (name,))
    for key, value in rig.items():
        merged[key] = value if key in RIG_HEADER else {**section('rig', merged, key), **section('rig', rig, key)}
    return merged


def compile_scenario(path):
    """Load ``path`` and return its :class:`GraphPlan` (raises :class:`ConfigError`)."""
    spec = load_yaml(path, 'scenario')
    return compile_documents(*scenario_documents(spec), os.path.splitext(os.path.basename(path))[0])


def scenario_documents(spec):
    """``(scenario, rig, controller set)``: the scenario mapping and the two files it names, loaded
    (the rig with its ``extends`` merged); what :func:`compile_documents` takes."""
    known_keys('', spec, SCENARIO_KEYS)
    for key in ('rig', 'controllers', 'duration_s'):
        if key not in spec:
            raise ConfigError(key, 'is required')
    return spec, load_rig(spec['rig']), _named_config('controllers', spec['controllers'])


def compile_documents(spec, rig, ctrl, default_name):
    """The :class:`GraphPlan` of a scenario mapping, its merged rig and its controller set (dicts, as
    :func:`scenario_documents` loads them, possibly edited: a sweep point); ``default_name`` names the
    scenario if it has no ``name``."""
    known_keys('', spec, SCENARIO_KEYS)
    known_keys('controllers', ctrl, ('name', 'description', 'dofs', 'controllers', 'allocation'))

    duration = positive('duration_s', spec['duration_s'], 's')
    rate = in_range('control_rate_hz', spec.get('control_rate_hz', 1000.0), 1.0, 1e5, unit='Hz')
    sensors = choice('sensors', spec.get('sensors', 'modelled'), ('ideal', 'modelled'))
    seed = spec.get('noise_seed', 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 31 - 1:
        raise ConfigError('noise_seed', f'{seed!r} must be an integer in [0, 2^31 - 2] '
                                        '(the accelerometers use noise_seed + 1)')
    timeouts = known_keys('timeouts', spec.get('timeouts', {}), ('startup_s', 'command_s'))
    kind = rig.get('kind', DEFAULT_KIND)
    stages = rig_kind(kind).stages(spec, rig, RunSettings(rate_hz=rate, duration_s=duration,
                                                          ideal=sensors == 'ideal', noise_seed=seed,
                                                          timeouts=timeouts))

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
        values = section('controllers.controllers', controllers, dof)
        type_name = choice(f'controllers.controllers.{dof}.type', values.pop('type', 'rlq'), tuple(CONTROLLER_TYPES))
        controller_type = CONTROLLER_TYPES[type_name]
        times, reference_steps, ramps = steps(f'references.{dof}', references.get(dof, []), 'value', ramps=True)
        values.update({'dof': dof, 'control_rate_hz': rate, 'reference': stages.start[dof],
                       'reference_steps.times_s': times, 'reference_steps.values': reference_steps,
                       'reference_steps.ramps_s': ramps})
        if any(p.name == 'initial_effort' for p in controller_type.parameters):
            values['initial_effort'] = stages.initial_effort.get(dof, 0.0)
        if dof == stages.dofs[0] or dof in stages.gaps:   # a gap (the beam: its angle)
            for j, value in enumerate(reference_steps):
                in_range(f'references.{dof}[{j}].value', value, *stages.gap_stops,
                         unit='(between the mechanical stops)')
        name = f'{dof}_{type_name}'
        nodes.append(NodeLaunch(name, Role.CONTROLLER, controller_type.plugin,
                                resolve(controller_type.parameters, values, name), f'{dof}/effort',
                                f'{dof} controller', 'maglev_controllers', controller_type.executable, dof=dof))
    allocation = section('controllers', ctrl, 'allocation')
    expected = methods[tuple(controlled)]
    allocation['method'] = choice('controllers.allocation.type', allocation.pop('type', expected), (expected,))
    allocation['dofs'] = controlled
    allocation.setdefault('gap_names', list(stages.gaps))
    for key, value in stages.allocation_defaults.items():
        allocation.setdefault(key, value)
    nodes.append(NodeLaunch('allocation_node', Role.ALLOCATION, 'maglev_controllers.allocation_node:AllocationNode',
                            resolve(ALLOCATION_PARAMETERS, allocation, 'allocation_node'), 'coil_command',
                            'allocation', 'maglev_controllers', 'allocation_node'))

    metrics = known_keys('metrics', spec.get('metrics', {}), ('reference_step', 'disturbance', 'rms'))
    _check_metrics(metrics, duration, stages.dofs + stages.gaps)
    plan = GraphPlan(scenario=spec.get('name', default_name),
                     rig=rig.get('name', spec['rig']), controller=ctrl.get('name', spec['controllers']),
                     duration_s=duration, control_rate_hz=rate, nodes=nodes, metrics=metrics,
                     dofs=stages.dofs, controlled=controlled, kind=kind, gaps=stages.gaps,
                     sensor_geometry=stages.sensor_geometry, gap_range=stages.gap_range,
                     gap_unit=stages.gap_unit, gap_stops=stages.gap_stops)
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
        positive('metrics.rms.period_s', entry.get('period_s', RMS_PERIOD_S), 's')
        points = entry.get('points', RMS_POINTS)
        if isinstance(points, bool) or not isinstance(points, int) or points < 1:
            raise ConfigError('metrics.rms.points', f'{points!r} must be a positive integer')
