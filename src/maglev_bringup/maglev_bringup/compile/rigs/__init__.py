"""Rig kinds: each kind of rig is one module that declares what it contributes, once.

A rig file (``config/rigs/<name>.yaml``) names its ``kind``: a name registered in the
entry-point group ``maglev.rig_kinds`` (``name = module:RIG_KIND`` in a distribution's
``setup.py``; the built-in kinds below are registered in maglev_bringup's), or the
dotted path of any importable module (``my_lab.rigs.spring``) that defines
``RIG_KIND``; either is a :class:`~maglev_bringup.compile.plan.RigKind`.  A kind
gives the nodes of its plant, sensor models and measurement (with their roles,
node classes, output topics and parameter values), its coordinates and gaps,
and the plain model objects the no-ROS loop and the emulated device step;
scenario compilation, the no-ROS loop, the graph runner, the container and the
HIL runner all take the rig from there.  ``docs/extending.md`` walks through a
new kind.

Built-in kinds: ``ems_vehicle`` (seed 001), ``levitated_ball`` (seed 002),
``pivoted_beam`` (seed 000), ``triangular_plate`` (seed 003).
"""

import functools
import importlib

from maglev_bringup.compile.plan import RigKind
from maglev_common import plugins
from maglev_common.validation import ConfigError

DEFAULT_KIND = 'ems_vehicle'
_OWN = ('; a kind of your own is registered in that group or named by its module path '
        '(package.module defining RIG_KIND)')


@functools.cache
def rig_kinds():
    """Registered rig kind name -> its entry point (not loaded): the entry-point group
    ``maglev.rig_kinds`` of the installed distributions (:mod:`maglev_common.plugins`)."""
    return plugins.entries(plugins.RIG_KINDS_GROUP)


def rig_kind(name, field_name='rig.kind'):
    """The :class:`~maglev_bringup.compile.plan.RigKind` called ``name``: a registered kind (loaded
    when asked for), else the module path of one.  Errors are :class:`ConfigError` of
    ``field_name``: an unknown name lists the registered kinds; a registered entry that cannot be
    loaded or is not a RigKind names the entry and its distribution."""
    registered = rig_kinds()
    if not isinstance(name, str) or not name:
        raise ConfigError(field_name, f'{name!r} must be a rig kind: one of {", ".join(sorted(registered))}, '
                                      'or the module path of one (package.module defining RIG_KIND)')
    if name in registered:
        try:
            return plugins.load(registered[name], RigKind)
        except ConfigError as error:
            raise ConfigError(field_name, str(error)) from None
    if '.' not in name:
        raise plugins.unknown(field_name, name, plugins.RIG_KINDS_GROUP, registered, 'rig kind', _OWN)
    try:
        module = importlib.import_module(name)
    except ImportError as error:
        raise ConfigError(field_name, f'cannot import the rig kind module {name!r}: {error}') from None
    kind = getattr(module, 'RIG_KIND', None)
    if not isinstance(kind, RigKind):
        raise ConfigError(field_name, f'module {name!r} defines no RIG_KIND (a maglev_bringup.compile.plan.RigKind)')
    return kind
