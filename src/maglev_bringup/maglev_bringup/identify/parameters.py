"""The parameters a fit varies: dotted paths into a scenario's rig or controller set, with starts and bounds.

``--params PATH[,PATH...]``, each ``PATH[=START][@LOW:HIGH]`` in the ``--set`` syntax
(:mod:`maglev_bringup.compile.overrides`): ``rig.plant.mass``, ``rig.plant.magnet_kv[2]=7.0e-4``,
``rig.plant.stiffness[3]=100@0:5000``.  A path must name one number of the rig file
(``rig.<section>.<key>[i]``) or of the controller set (``controller_set...``); the scenario's own
values (rate, duration, references) are the experiment, not the model, and are refused.

Without ``=START`` a parameter starts at the value the rig file (or the controller set) gives it: the
documents a fit starts from are the scenario's with the overrides of those two documents removed
(:func:`model_scenario`), never the run's own ``--set`` values.  Without ``@LOW:HIGH`` a positive
start is bounded to [start/2, 2 start], a negative or zero-crossing one is unbounded; a parameter that
starts at 0 needs bounds (its size would be unknown).  Pure: no files.
"""

import re

from maglev_bringup.compile.overrides import DOCUMENT_PREFIXES, get_value, parse_path, set_value, unaliased
from maglev_common.validation import ConfigError

from .fit import Bounded

_SPEC = re.compile(r'^(?P<path>[^=@]+?)(?:=(?P<start>[^@]+))?(?:@(?P<low>[^:]+):(?P<high>.+))?$')
#: Default bounds of a positive start, as factors of it.
DEFAULT_BOUND_FACTORS = (0.5, 2.0)


def split_specs(text):
    """The comma-separated specs of ``--params`` (a comma inside ``[...]`` does not split)."""
    specs, depth, current = [], 0, ''
    for char in text:
        depth += char == '['
        depth -= char == ']'
        if char == ',' and depth == 0:
            specs.append(current.strip())
            current = ''
        else:
            current += char
    specs.append(current.strip())
    return [s for s in specs if s]


def _number(field_name, text):
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(field_name, f'{text!r} is not a number') from None
    if value != value:
        raise ConfigError(field_name, 'is NaN')
    return value


def model_scenario(spec):
    """``(spec without the overrides of its rig and controller set, [the removed paths])``: the documents a
    fit starts from are the rig file's and the controller set's as they are, while the scenario's own
    overrides (the experiment: rate, actuation, references) stay."""
    overrides = dict(spec.get('overrides') or {})
    removed = [p for p in overrides if parse_path(f'overrides.{p}', p)[0] in DOCUMENT_PREFIXES]
    kept = {p: v for p, v in overrides.items() if p not in removed}
    spec = {k: v for k, v in spec.items() if k != 'overrides'}
    if kept:
        spec['overrides'] = kept
    return spec, removed


def parse_parameters(text, documents, field_name='--params'):
    """``[Bounded]`` named by their paths, from ``--params`` ``text``, with starts from ``documents``
    (``{'scenario': ..., 'rig': ..., 'controller_set': ...}``); a :class:`ConfigError` naming the spec
    that names no number of the rig or controller set, or gives a start outside its bounds."""
    specs = split_specs(text or '')
    if not specs:
        raise ConfigError(field_name, 'names no parameter (e.g. --params rig.plant.mass,rig.plant.magnet_kv[2])')
    parameters, seen = [], set()
    for spec in specs:
        match = _SPEC.match(spec)
        if not match:
            raise ConfigError(field_name, f'{spec!r} must be PATH[=START][@LOW:HIGH]')
        path = match.group('path').strip()
        where = f'{field_name} {path}'
        document, segments = parse_path(where, path)
        if document not in DOCUMENT_PREFIXES:
            raise ConfigError(where, 'names no parameter of the model: a fitted path is in the rig '
                                     '(rig.<section>.<key>) or the controller set (controller_set.<key>...)')
        try:
            value = get_value(where, documents, path)
        except ConfigError as error:
            raise ConfigError(where, f'names no parameter: {error.message}') from None
        if isinstance(value, list):
            raise ConfigError(where, f'is a list of {len(value)}: name one element ({path}[0] .. '
                                     f'{path}[{len(value) - 1}])')
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(where, f'is {value!r}, not a number')
        if path in seen:
            raise ConfigError(where, 'is named twice')
        seen.add(path)
        start = _number(f'{where} start', match.group('start')) if match.group('start') else float(value)
        if match.group('low') is not None:
            low, high = _number(f'{where} low', match.group('low')), _number(f'{where} high', match.group('high'))
            if not low < high:
                raise ConfigError(where, f'bounds {low:g}:{high:g} must have low < high')
        elif start > 0.0:
            low, high = start * DEFAULT_BOUND_FACTORS[0], start * DEFAULT_BOUND_FACTORS[1]
        elif start == 0.0:
            raise ConfigError(where, 'starts at 0: give its bounds (PATH@LOW:HIGH), which set its scale')
        else:
            low, high = -float('inf'), float('inf')
        if not low <= start <= high:
            raise ConfigError(where, f'start {start:g} is outside its bounds [{low:g}, {high:g}]')
        parameters.append(Bounded(path, start, low, high))
    return parameters


def edits(parameters, values):
    """The edits (:func:`~maglev_bringup.compile.overrides.apply_edits`) setting each parameter to its value."""
    return [(f'identify {p.name}', p.name, float(v)) for p, v in zip(parameters, values)]


def rig_sections(rig, values):
    """The sections of a rig file that ``extends`` the rig document ``rig`` and sets ``values``
    (``{rig path: value}``): ``{section: {key: value}}``, a list whole (``extends`` replaces a key whole),
    its other elements ``rig``'s."""
    documents = {'rig': unaliased(rig)}
    keys = {}
    for path, value in values.items():
        segments = parse_path(path, path)[1]
        set_value(path, documents, path, value)
        keys.setdefault(segments[0], []).append(segments[1])
    return {section: {key: get_value(section, documents, f'rig.{section}.{key}') for key in dict.fromkeys(names)}
            for section, names in keys.items()}
