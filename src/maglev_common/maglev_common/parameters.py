"""Declared, typed and range-checked node parameters, shared by nodes and tools.

Each node module lists its parameters as :class:`ParameterSpec` entries.  The
same list is used

* by the node, to declare every parameter with a descriptor (description,
  unit, range, read-only) and to validate values on start and on change;
* by ``maglev run`` and the no-ROS closed loop, to validate a scenario's
  parameters before anything starts (:func:`resolve`), so that the same
  values reach the same model code whichever way it runs.
"""

import math
from dataclasses import dataclass

from .validation import ConfigError, finite, shown


@dataclass(frozen=True)
class ParameterSpec:
    """One node parameter.

    Attributes
    ----------
    name : str
        ROS parameter name (dots allowed).
    default : bool, int, float, str, list of float or list of str
        Default value; its type is the parameter's type.
    description : str
        What it is, with sign conventions.
    unit : str
        SI unit of the value (or of each element).
    low, high : float
        Allowed range of a number or of each element of a number list.
    length : int or None
        Required length of a list.
    choices : tuple of str or None
        Allowed values of a string.
    read_only : bool
        False if the node applies changes at run time (``ros2 param set``).
    strings : bool
        A list of strings even though the default list is empty.
    """

    name: str
    default: object
    description: str
    unit: str = ''
    low: float = -math.inf
    high: float = math.inf
    length: int = None
    choices: tuple = None
    read_only: bool = True
    strings: bool = False

    @property
    def kind(self):
        """One of ``bool``, ``int``, ``float``, ``str``, ``floats``, ``strs``."""
        d = self.default
        if isinstance(d, bool):
            return 'bool'
        if isinstance(d, int):
            return 'int'
        if isinstance(d, float):
            return 'float'
        if isinstance(d, str):
            return 'str'
        if isinstance(d, (list, tuple)):
            return 'strs' if self.strings or (d and isinstance(d[0], str)) else 'floats'
        raise TypeError(f'unsupported default for {self.name}: {d!r}')

    def range_text(self):
        """Human-readable allowed range, e.g. ``[0, 5] V``."""
        if self.choices:
            return 'one of ' + ', '.join(self.choices)
        if self.kind in ('float', 'int', 'floats'):
            return f'[{self.low:g}, {self.high:g}] {self.unit}'.rstrip()
        return ''

    def check(self, value, field=None):
        """Return ``value`` converted to this parameter's type, or raise :class:`ConfigError`."""
        field = field or self.name
        kind = self.kind
        if kind == 'bool':
            if not isinstance(value, bool):
                raise ConfigError(field, f'{value!r} is not true/false')
            return value
        if kind == 'str':
            if not isinstance(value, str):
                raise ConfigError(field, f'{value!r} is not a string')
            if self.choices and value not in self.choices:
                raise ConfigError(field, f'{value!r} is not {self.range_text()}')
            return value
        if kind == 'strs':
            if isinstance(value, str) or not hasattr(value, '__iter__') or \
                    not all(isinstance(v, str) for v in value):
                raise ConfigError(field, f'{value!r} is not a list of strings')
            values = list(value)
        elif kind == 'floats':
            if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
                raise ConfigError(field, f'{value!r} is not a list of numbers')
            values = [self._number(f'{field}[{i}]', v) for i, v in enumerate(value)]
        else:
            number = self._number(field, value)
            if kind == 'int':
                if float(number) != int(number):
                    raise ConfigError(field, f'{value!r} is not an integer')
                return int(number)
            return number
        if self.length is not None and len(values) != self.length:
            raise ConfigError(field, f'has {len(values)} elements, {self.length} are required')
        return values

    def _number(self, field, value):
        value = finite(field, value, self.unit)
        if value < self.low or value > self.high:
            raise ConfigError(field, f'{shown(value)} is outside the allowed range {self.range_text()}')
        return value


def resolve(specs, values, node_name):
    """Full, validated parameter dict of a node from defaults and ``values``.

    Raises :class:`ConfigError` naming ``<node_name>.<parameter>`` for an
    unknown name or a bad value.
    """
    by_name = {s.name: s for s in specs}
    unknown = sorted(set(values) - set(by_name))
    if unknown:
        raise ConfigError(f'{node_name}.{unknown[0]}',
                          f'unknown parameter; known are {", ".join(sorted(by_name))}')
    resolved = {}
    for spec in specs:
        value = values.get(spec.name, spec.default)
        resolved[spec.name] = spec.check(value, f'{node_name}.{spec.name}')
    return resolved
