"""Plug-ins by entry point: what a distribution registers in a group, found by name.

As ROS finds a controller by name through pluginlib (a class declared by a package, loaded
when asked for), the maglev stack finds its controller types and rig kinds in two
entry-point groups of the installed distributions (``importlib.metadata``):

- ``maglev.controller_types``: ``name = module:ATTRIBUTE``, a
  :class:`maglev_controllers.config.ControllerType` (``type: <name>`` in a controller set);
- ``maglev.rig_kinds``: ``name = module:ATTRIBUTE``, a
  :class:`maglev_bringup.compile.plan.RigKind` (``kind: <name>`` in a rig file).

The built-in ones are registered the same way, in their packages' ``setup.py``; a package
from outside the repository adds its own in its ``setup.py`` and is found once it is
installed (or its ``site-packages`` is on ``PYTHONPATH``): no table of this repository
changes.  ``docs/extending.md`` walks through one.

Errors name the entry and the distribution that registered it: a name two distributions
register, an entry that cannot be imported, an entry that is not of the group's kind.
"""

import importlib.metadata

from .validation import ConfigError

CONTROLLER_TYPES_GROUP = 'maglev.controller_types'
RIG_KINDS_GROUP = 'maglev.rig_kinds'


def distribution_of(entry):
    """``name version`` of the distribution that registered ``entry`` (an
    :class:`importlib.metadata.EntryPoint`), or ``'an unknown distribution'``."""
    dist = getattr(entry, 'dist', None)
    if dist is None:
        return 'an unknown distribution'
    return f'{dist.metadata["Name"]} {dist.version}'


def entries(group):
    """``{name: EntryPoint}`` of the entry-point ``group``, none of them loaded.

    A name registered by two distributions is a :class:`ConfigError` naming both (which one
    would be meant is not the order of ``sys.path``'s business).
    """
    found = {}
    for entry in importlib.metadata.entry_points(group=group):
        other = found.get(entry.name)
        if other is not None and distribution_of(other) != distribution_of(entry):
            raise ConfigError(f'{group}.{entry.name}', f'is registered twice: {other.value!r} by '
                                                       f'{distribution_of(other)} and {entry.value!r} by '
                                                       f'{distribution_of(entry)}; uninstall one')
        found.setdefault(entry.name, entry)
    return found


def load(entry, kind):
    """The object ``entry`` points at, checked to be a ``kind`` (a class).

    An entry that fails to import (any exception: a plug-in's module is not ours to trust) or
    whose object is not a ``kind`` is a :class:`ConfigError` whose field is
    ``<group>.<name>``, naming the entry's value and its distribution.
    """
    field = f'{entry.group}.{entry.name}'
    try:
        value = entry.load()
    except Exception as error:   # noqa: BLE001 - whatever a plug-in's import raises is named, not raised
        raise ConfigError(field, f'the entry point {entry.value!r} of {distribution_of(entry)} cannot be '
                                 f'loaded: {type(error).__name__}: {error}') from None
    if not isinstance(value, kind):
        raise ConfigError(field, f'the entry point {entry.value!r} of {distribution_of(entry)} is a '
                                 f'{type(value).__module__}.{type(value).__qualname__}, not a '
                                 f'{kind.__module__}.{kind.__qualname__}')
    return value


def unknown(field, name, group, registered, what, hint=''):
    """The :class:`ConfigError` of a ``name`` no distribution registers in ``group``, listing the
    ``registered`` names; ``what`` says what the name is ('controller type'), ``hint`` is added."""
    listed = ', '.join(sorted(registered)) or 'none'
    return ConfigError(field, f'{name!r} is not a registered {what} (entry points {group}: {listed}){hint}')
