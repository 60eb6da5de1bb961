"""Input validation that names the offending field and the allowed range.

Every parameter that reaches a model, a filter or a node passes through these
checks, so that bad input fails early with a message such as
``plant.mass: -3.0 is outside the allowed range (0, inf) kg`` instead of a
traceback deep inside numpy.
"""

import math


class ConfigError(ValueError):
    """A configuration or parameter value is invalid.

    Parameters
    ----------
    field : str
        Dotted path of the offending field, e.g. ``plant.magnet_kv[2]``.
    message : str
        What is wrong and what is allowed.
    """

    def __init__(self, field, message):
        self.field = field
        self.message = message
        super().__init__(f'{field}: {message}')


def shown(value):
    """A number as messages show it: ``%g`` (``1e+06``, ``0.0045``), or every digit where ``%g`` would
    round it (``1.0000001``: not ``1``, which would read as inside a range that ends at 1)."""
    text = f'{value:g}'
    return text if float(text) == value else repr(float(value))


def _describe_range(low, high, low_open, high_open, unit):
    left = '(' if low_open else '['
    right = ')' if high_open else ']'
    text = f'{left}{low:g}, {high:g}{right}'
    return f'{text} {unit}'.rstrip()


def finite(field, value, unit=''):
    """Return ``value`` as a float, or raise if it is not a finite number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(field, f'{value!r} is not a number{" (" + unit + ")" if unit else ""}')
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(field, f'{value!r} is not finite')
    return value


def in_range(field, value, low=-math.inf, high=math.inf, *, low_open=False,
             high_open=False, unit=''):
    """Return ``value`` as a float inside ``[low, high]`` (ends optionally open)."""
    value = finite(field, value, unit)
    below = value <= low if low_open else value < low
    above = value >= high if high_open else value > high
    if below or above:
        allowed = _describe_range(low, high, low_open, high_open, unit)
        raise ConfigError(field, f'{shown(value)} is outside the allowed range {allowed}')
    return value


def positive(field, value, unit=''):
    """Return ``value`` as a float that is strictly positive."""
    return in_range(field, value, 0.0, math.inf, low_open=True, unit=unit)


def non_negative(field, value, unit=''):
    """Return ``value`` as a float that is zero or positive."""
    return in_range(field, value, 0.0, math.inf, unit=unit)


def integer(field, value, low=-math.inf, high=math.inf):
    """Return ``value`` as an int inside ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(field, f'{value!r} is not an integer')
    if value < low or value > high:
        raise ConfigError(field, f'{value} is outside the allowed range [{low:g}, {high:g}]')
    return value


def vector(field, values, length=None, check=finite, **check_kwargs):
    """Return ``values`` as a tuple of floats, each checked by ``check``.

    Parameters
    ----------
    field : str
        Field name used in error messages; elements are reported as ``field[i]``.
    values : sequence of float
    length : int, optional
        Required number of elements.
    check : callable
        One of the scalar checks of this module.
    """
    if isinstance(values, (str, bytes)) or not hasattr(values, '__len__'):
        raise ConfigError(field, f'{values!r} is not a list of numbers')
    if length is not None and len(values) != length:
        raise ConfigError(field, f'has {len(values)} elements, {length} are required')
    return tuple(check(f'{field}[{i}]', v, **check_kwargs) for i, v in enumerate(values))


def choice(field, value, allowed):
    """Return ``value`` if it is one of ``allowed``."""
    if value not in allowed:
        raise ConfigError(field, f'{value!r} is not one of {", ".join(map(repr, allowed))}')
    return value


def known_keys(field, mapping, allowed):
    """Raise if ``mapping`` has a key outside ``allowed`` (catches typos)."""
    if not isinstance(mapping, dict):
        raise ConfigError(field, f'must be a mapping, got {type(mapping).__name__}')
    unknown = sorted((str(k) for k in set(mapping) - set(allowed)))
    if unknown:
        prefix = f'{field}.' if field else ''
        raise ConfigError(f'{prefix}{unknown[0]}',
                          f'unknown key; allowed keys are {", ".join(sorted(allowed))}')
    return mapping


def require_module(module, field, package=None):
    """Import ``module`` for the optional feature ``field`` (e.g. ``export.format``), or refuse it by name.

    mcap, dask and pyarrow are imported only by the one feature that needs them and have no rosdep
    key; a standard ROS install may lack them.
    """
    import importlib
    try:
        return importlib.import_module(module)
    except ImportError as error:
        raise ConfigError(field, f'needs the Python package {package or module.split(".")[0]} ({error}); '
                                 'install it, e.g. pip install -r requirements-python.txt') from None
