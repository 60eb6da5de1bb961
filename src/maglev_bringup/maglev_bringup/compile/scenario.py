"""Scenario files: load, validate, and compile into one parameter set per node.

A scenario names a rig (``config/rigs/<rig>.yaml``: plant and sensor values)
and a controller set (``config/controllers/<name>.yaml``), and adds the run:
duration, control rate, sensor mode, initial state, reference steps,
disturbances and the metrics to compute.  :func:`compile_scenario` turns it
into a :class:`GraphPlan`: the nodes of the graph in data-flow order, each with
its complete, validated parameter values.  Every value is checked before
anything starts, and errors name the field (``disturbances.added_mass[0].time_s``).
A scenario's ``overrides`` (and ``maglev run --set``) set values of the
scenario, the rig or the controller set by dotted path (:mod:`maglev_bringup.compile.overrides`)
before it is compiled.
"""

import os
import shutil

import yaml

from maglev_bringup.share import config_dir
from maglev_common.actuation import NEXT_TICK, ON_ARRIVAL, actuation_mode
from maglev_common.parameters import resolve
from maglev_common.topics import COIL_COMMAND, effort
from maglev_common.validation import ConfigError, choice, in_range, known_keys, positive, vector
from maglev_controllers.config import (ALLOCATION_PARAMETERS, controller_type as registered_controller_type,
                                       controller_types)

from .overrides import DOCUMENT_PREFIXES, apply_edits, unaliased
from .plan import GraphPlan, NodeLaunch, Role, RunSettings
from .rigs import DEFAULT_KIND, rig_kind
from .scenario_fields import RIG_HEADER, RMS_PERIOD_S, RMS_POINTS, section, steps
from .stages import build_stages

SCENARIO_KEYS = ('name', 'description', 'rig', 'controllers', 'duration_s', 'control_rate_hz', 'actuation',
                 'sensors', 'noise_seed', 'initial', 'references', 'disturbances', 'sensor_faults',
                 'coil_kv', 'metrics', 'timeouts', 'overrides')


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


def compile_scenario(path, overrides=()):
    """Load ``path`` and return its :class:`GraphPlan` (raises :class:`ConfigError`).

    ``overrides``: ``[(path, value)]`` set after the file's own ``overrides`` (``maglev run --set``;
    paths as in :mod:`maglev_bringup.compile.overrides`); an error that one of them causes is named by it
    (``--set rig.plant.mass: plant_node.mass: -1 is outside the allowed range [0, 100000] kg``).
    """
    return compile_spec(load_yaml(path, 'scenario'), os.path.splitext(os.path.basename(path))[0],
                        [(f'--set {p}', p, v) for p, v in overrides])


def compile_spec(spec, default_name, edits=()):
    """The :class:`GraphPlan` of a scenario mapping with its ``overrides`` and then ``edits`` applied
    (:func:`scenario_documents`); ``default_name`` names the scenario if it has no ``name``.

    An error that an override or edit causes is named by the first one after which the scenario no
    longer compiles.
    """
    spec, edits = _split_overrides(spec, edits)
    try:
        return compile_documents(*scenario_documents(spec, edits), default_name)
    except ConfigError as error:
        if not edits:
            raise
        raise _blamed(error, spec, edits, default_name) from None


def _split_overrides(spec, edits):
    """``(spec without its overrides, its overrides as edits followed by edits)``."""
    overrides = spec.get('overrides')
    overrides = {} if overrides is None else overrides
    if not isinstance(overrides, dict):
        raise ConfigError('overrides', 'must be a mapping of dotted paths to values (e.g. rig.plant.mass: 90.0)')
    own = [(f'overrides.{path}', path, value) for path, value in overrides.items()]
    return {k: v for k, v in spec.items() if k != 'overrides'}, own + list(edits)


def _blamed(error, spec, edits, default_name):
    """``error`` named by the first of ``edits`` with which ``spec`` no longer compiles, with the error that
    edit brings; ``error`` as it is if ``spec`` fails without any edit."""
    for count in range(len(edits)):
        try:
            compile_documents(*scenario_documents(spec, edits[:count]), default_name)
        except ConfigError as failure:
            return error if count == 0 else _named_by(edits[count - 1], failure)
    return _named_by(edits[-1], error)


def _named_by(edit, error):
    field_name, path, _ = edit
    if error.field in (field_name, path):
        return ConfigError(field_name, error.message)
    return ConfigError(field_name, f'{error.field}: {error.message}')


def scenario_documents(spec, edits=()):
    """``(scenario, rig, controller set)``: the scenario mapping and the two files it names, loaded (the
    rig with its ``extends`` merged), with the scenario's ``overrides`` and then ``edits`` applied (edits
    as :func:`~maglev_bringup.compile.overrides.apply_edits` takes them); what :func:`compile_documents` takes.

    The scenario's own values are set first: an edit of ``rig`` or ``controllers`` changes the documents
    the other edits reach.  The documents are copies (YAML aliases too): editing them changes no file.
    """
    known_keys('', spec, SCENARIO_KEYS)
    spec, edits = _split_overrides(spec, edits)
    documents = {'scenario': unaliased(spec)}
    apply_edits(documents, edits, 'scenario')
    spec = documents['scenario']
    for key in ('rig', 'controllers', 'duration_s'):
        if key not in spec:
            raise ConfigError(key, 'is required')
    documents.update(rig=unaliased(load_rig(spec['rig'])),
                     controller_set=unaliased(_named_config('controllers', spec['controllers'])))
    for document in DOCUMENT_PREFIXES:
        apply_edits(documents, edits, document)
    return spec, documents['rig'], documents['controller_set']


def write_scenario_record(scenario, overrides, out):
    """Write ``out/scenario.yaml``, the scenario as run, and return its path: a copy of the file
    ``scenario``, with ``overrides`` (``[(path, value)]``, ``--set``) added to its own ``overrides`` (one
    that sets a path the file overrides takes its place), so that ``maglev report`` and a rerun of the
    record compile the same plan."""
    record = os.path.join(out, 'scenario.yaml')
    if overrides:
        spec = load_yaml(scenario, 'scenario')
        given = dict(overrides)
        merged = {p: v for p, v in (spec.get('overrides') or {}).items() if p not in given}
        merged.update(given)
        with open(record, 'w', encoding='utf-8') as stream:
            yaml.safe_dump(dict(spec, overrides=merged), stream, sort_keys=False)
    elif os.path.abspath(scenario) != os.path.abspath(record):
        shutil.copyfile(scenario, record)
    return record


def compile_documents(spec, rig, ctrl, default_name):
    """The :class:`GraphPlan` of a scenario mapping, its merged rig and its controller set (dicts, as
    :func:`scenario_documents` returns them); ``default_name`` names the scenario if it has no ``name``."""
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
    actuation = _actuation(spec, ctrl)
    kind = rig.get('kind', DEFAULT_KIND)
    stages = rig_kind(kind).stages(spec, rig, RunSettings(rate_hz=rate, duration_s=duration,
                                                          ideal=sensors == 'ideal', noise_seed=seed,
                                                          timeouts=timeouts, actuation=actuation))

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
        type_name = values.pop('type', 'rlq')
        controller_type = registered_controller_type(type_name, f'controllers.controllers.{dof}.type')
        times, reference_steps, ramps = steps(f'references.{dof}', references.get(dof, []), 'value', ramps=True)
        values.update({'dof': dof, 'control_rate_hz': rate, 'actuation': actuation, 'reference': stages.start[dof],
                       'reference_steps.times_s': times, 'reference_steps.values': reference_steps,
                       'reference_steps.ramps_s': ramps})
        if any(p.name == 'initial_effort' for p in controller_type.parameters):
            values['initial_effort'] = stages.initial_effort.get(dof, 0.0)
        if dof == stages.dofs[0] or dof in stages.gaps:   # a gap (the beam: its angle)
            for j, value in enumerate(reference_steps):
                in_range(f'references.{dof}[{j}].value', value, *stages.gap_stops,
                         unit='(between the mechanical stops)')
        name = f'{dof}_{type_name}'
        nodes.append(NodeLaunch(name=name, role=Role.CONTROLLER, plugin=controller_type.plugin,
                                parameters=resolve(controller_type.parameters, values, name), topic=effort(dof),
                                stage=f'{dof} controller', package=controller_type.package,
                                executable=controller_type.executable, dof=dof))
    allocation = section('controllers', ctrl, 'allocation')
    expected = methods[tuple(controlled)]
    allocation['method'] = choice('controllers.allocation.type', allocation.pop('type', expected), (expected,))
    allocation['dofs'] = controlled
    allocation.setdefault('gap_names', list(stages.gaps))
    for key, value in stages.allocation_defaults.items():
        allocation.setdefault(key, value)
    nodes.append(NodeLaunch(name='allocation_node', role=Role.ALLOCATION,
                            plugin='maglev_controllers.allocation_node:AllocationNode',
                            parameters=resolve(ALLOCATION_PARAMETERS, allocation, 'allocation_node'),
                            topic=COIL_COMMAND, stage='allocation', package='maglev_controllers',
                            executable='allocation_node'))

    metrics = known_keys('metrics', spec.get('metrics', {}), ('reference_step', 'disturbance', 'rms'))
    _check_metrics(metrics, duration, stages.dofs + stages.gaps)
    plan = GraphPlan(scenario=spec.get('name', default_name),
                     rig=rig.get('name', spec['rig']), controller=ctrl.get('name', spec['controllers']),
                     duration_s=duration, control_rate_hz=rate, actuation=actuation, nodes=nodes, metrics=metrics,
                     dofs=stages.dofs, controlled=controlled, kind=kind, gaps=stages.gaps,
                     sensor_geometry=stages.sensor_geometry, gap_range=stages.gap_range,
                     gap_unit=stages.gap_unit, gap_stops=stages.gap_stops)
    # Build every stage once, as the nodes will: cross-field checks (gaps inside
    # the stops, list lengths against the DOFs) fail here, before any process starts.
    build_stages(plan)
    return plan


def _actuation(spec, ctrl):
    """The scenario's ``actuation`` (:mod:`maglev_common.actuation`): as given, else ``next_tick`` when every
    controller type of the set designs for the one-period delay and ``on_arrival`` when one does not (the
    seeds' H2/Hinf, PID, lead and observer designs are continuous or placed for their own timing)."""
    types = {}
    for dof, values in (ctrl.get('controllers') or {}).items():
        type_name = values.get('type', 'rlq') if isinstance(values, dict) else 'rlq'
        if isinstance(type_name, str) and type_name in controller_types():
            types[dof] = type_name
    unable = {dof: t for dof, t in types.items() if not controller_types()[t].next_tick}
    if 'actuation' not in spec:
        return ON_ARRIVAL if unable else NEXT_TICK
    actuation = actuation_mode('actuation', spec['actuation'])
    if actuation == NEXT_TICK and unable:
        dof, type_name = next(iter(unable.items()))
        raise ConfigError('actuation', f'next_tick: the {dof} controller is of type {type_name}, which cannot be '
                                       'designed for the one-period delay (types that can: '
                                       f'{sorted(t for t, c in controller_types().items() if c.next_tick)}); '
                                       'use actuation: on_arrival')
    return actuation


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
