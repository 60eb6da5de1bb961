"""Rig kinds: each kind of rig is one module that declares what it contributes, once.

A rig file (``config/rigs/<name>.yaml``) names its ``kind``: one of the built-in
kinds below, or the dotted path of any importable module (``my_lab.rigs.spring``)
that defines ``RIG_KIND``, a :class:`~maglev_bringup.compile.plan.RigKind`.  A kind
gives the nodes of its plant, sensor models and measurement (with their roles,
node classes, output topics and parameter values), its coordinates and gaps,
and the plain model objects the no-ROS loop and the emulated device step;
scenario compilation, the no-ROS loop, the graph runner, the container and the
HIL runner all take the rig from there.  ``docs/extending.md`` walks through a
new kind.

Built-in kinds: ``ems_vehicle`` (seed 001), ``levitated_ball`` (seed 002),
``pivoted_beam`` (seed 000), ``triangular_plate`` (seed 003).
"""

import importlib

from maglev_bringup.compile.plan import RigKind
from maglev_common.validation import ConfigError

BUILT_IN = ('ems_vehicle', 'levitated_ball', 'pivoted_beam', 'triangular_plate')
DEFAULT_KIND = 'ems_vehicle'


def rig_kind(name, field_name='rig.kind'):
    """The :class:`~maglev_bringup.compile.plan.RigKind` called ``name`` (built in or a module path)."""
    if not isinstance(name, str) or not name:
        raise ConfigError(field_name, f'{name!r} must be a rig kind: one of {", ".join(BUILT_IN)}, '
                                      'or the module path of one (package.module defining RIG_KIND)')
    if name in BUILT_IN:
        module_name = f'{__name__}.{name}'
    elif '.' in name:
        module_name = name
    else:
        raise ConfigError(field_name, f'{name!r} is not a built-in rig kind ({", ".join(BUILT_IN)}); '
                                      'a kind of your own is named by its module path (package.module)')
    try:
        module = importlib.import_module(module_name)
    except ImportError as error:
        raise ConfigError(field_name, f'cannot import the rig kind module {module_name!r}: {error}') from None
    kind = getattr(module, 'RIG_KIND', None)
    if not isinstance(kind, RigKind):
        raise ConfigError(field_name, f'module {module_name!r} defines no RIG_KIND (a maglev_bringup.compile.plan.RigKind)')
    return kind
