"""Dotted paths into the three documents a scenario is compiled from, and edits along them.

A path names a value of the scenario mapping (``control_rate_hz``,
``references.heave[0].value``), of its rig (``rig.plant.magnet_kv``: the rig
file after its ``extends``) or of its controller set
(``controller_set.controllers.heave.inverse_rho``); ``[i]`` indexes a list.  A
single key is the scenario's (``rig``, ``controllers``: which rig and set).
``maglev run/compare/sweep --set PATH=VALUE``, a scenario's ``overrides`` and
the points of a sweep are edits along such paths.  Pure: plain dicts and
lists, no files.
"""

import re

import yaml

from maglev_common.validation import ConfigError

#: The documents a path may start with; a path starting otherwise is in the scenario.
DOCUMENT_PREFIXES = ('rig', 'controller_set')
_SEGMENT = re.compile(r'^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$')


def parse_path(field_name, path):
    """``(document, [segments])`` of a dotted path; a segment is a key (str) or an index (int).

    ``document`` is ``rig``, ``controller_set`` or ``scenario``; a single key is the scenario's (``rig``:
    the name of its rig).
    """
    if not isinstance(path, str) or not path:
        raise ConfigError(field_name, f'{path!r} must be a dotted path (e.g. rig.plant.magnet_kv)')
    segments = []
    for part in path.split('.'):
        match = _SEGMENT.match(part)
        if not match:
            raise ConfigError(field_name, f'{path!r}: {part!r} is not a key or key[index]')
        segments.append(match.group(1))
        segments += [int(i) for i in re.findall(r'\[(\d+)\]', match.group(2))]
    if segments[0] in DOCUMENT_PREFIXES and len(segments) > 1:
        return segments[0], segments[1:]
    return 'scenario', segments


def dotted(document, segments):
    """The path text of ``segments`` in ``document`` (``rig.plant.stiffness[3]``)."""
    text = '' if document == 'scenario' else document
    for segment in segments:
        text += f'[{segment}]' if isinstance(segment, int) else f'{"." if text else ""}{segment}'
    return text


def _container(field_name, documents, path, create):
    """``(document name, segments, the mapping or list holding the last segment)`` of ``path`` in
    ``documents`` (``{name: mapping}``); with ``create``, missing mappings on the way are added (list
    elements never are)."""
    name, segments = parse_path(field_name, path)
    node = documents[name]
    for depth, segment in enumerate(segments[:-1]):
        problem = _step_problem(dotted(name, segments[:depth]), node, segment)
        if problem:
            raise ConfigError(field_name, problem)
        if not isinstance(segment, int) and segment not in node:
            if not create or isinstance(segments[depth + 1], int):
                raise ConfigError(field_name, f'{dotted(name, segments[:depth + 1])} is not set')
            node[segment] = {}
        node = node[segment]
    return name, segments, node


def get_value(field_name, documents, path):
    """The value at ``path`` in ``documents`` (``{name: mapping}``); an error naming ``field_name`` if it
    is not set."""
    name, segments, node = _container(field_name, documents, path, create=False)
    if isinstance(segments[-1], int):
        problem = _step_problem(dotted(name, segments[:-1]), node, segments[-1])
        if problem:
            raise ConfigError(field_name, problem)
    try:
        return node[segments[-1]]
    except (KeyError, IndexError, TypeError):
        raise ConfigError(field_name, 'is not set') from None


def set_value(field_name, documents, path, value):
    """Set ``path`` in ``documents`` (``{name: mapping}``) to ``value``; missing mappings on the way are
    created, list elements are not (an index must be inside the list)."""
    name, segments, node = _container(field_name, documents, path, create=True)
    problem = _step_problem(dotted(name, segments[:-1]), node, segments[-1])
    if problem:
        raise ConfigError(field_name, problem)
    node[segments[-1]] = value


def _step_problem(where, node, segment):
    """'' if ``segment`` (an index or a key) can be taken in ``node`` (at ``where``), else why not."""
    if isinstance(segment, int):
        if not isinstance(node, list):
            return f'{where} is not a list'
        if segment >= len(node):
            return f'{where} has no element [{segment}] (it has {len(node)})'
    elif not isinstance(node, dict):
        return f'{where} is not a mapping'
    return ''


def unaliased(value):
    """A copy of a YAML document in which no two places share an object: a YAML alias
    (``gap_2: *point``) becomes a copy, so that a path edits only the place it names."""
    if isinstance(value, dict):
        return {k: unaliased(v) for k, v in value.items()}
    if isinstance(value, list):
        return [unaliased(v) for v in value]
    return value


def apply_edits(documents, edits, document):
    """Apply those of ``edits`` that are in ``document`` to ``documents`` (``{name: mapping}``), in order.

    An edit is ``(field_name, path, value)``; ``field_name`` names it in errors.  A callable ``value`` is
    called as ``value(field_name, documents, path)`` for the value to set (a sweep's scale of the value
    there).
    """
    for field_name, path, value in edits:
        if parse_path(field_name, path)[0] == document:
            set_value(field_name, documents, path, value(field_name, documents, path) if callable(value) else value)


def parse_assignment(text):
    """``(path, value)`` of a ``--set PATH=VALUE`` argument; ``VALUE`` is YAML (``4.5e-3``, ``[1, 2]``,
    ``ideal``), read as in a scenario file (``yaml.safe_load``, YAML 1.1: ``1e6`` and ``7e-4`` are strings,
    ``1.0e+6`` and ``7.0e-4`` numbers)."""
    path, equals, value = text.partition('=')
    if not equals:
        raise ConfigError('--set', f'{text!r} must be PATH=VALUE (e.g. control_rate_hz=5000)')
    parse_path(f'--set {path}', path)
    try:
        return path, yaml.safe_load(value)
    except yaml.YAMLError as error:
        raise ConfigError(f'--set {path}', f'{value!r} is not a YAML value: {error}') from None
