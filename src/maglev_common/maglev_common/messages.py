"""Messages built on the data path without their generated constructors' defaults.

A generated Python message's ``__init__`` (rosidl_generator_py) imports and builds
a default for every field before the keyword arguments replace them: a
``DofEffort(header=h, ...)`` builds a ``Header`` and its ``Time`` only to drop
them.  That is most of the ~3-12 us a message of this graph costs to build, on
every message of every sample.  :class:`MessageBuilder` makes the message
without ``__init__`` and sets every field through the message's own properties
(the same conversions and, with ``ROS_PYTHON_CHECK_FIELDS=1``, the same
checks), so what it returns is the message the constructor would have made from
the same values (``test/test_messages.py``).

It relies on one property of the generated classes: their ``__slots__`` are the
fields' names with a leading underscore, then ``_check_fields``.  A message type
laid out otherwise (another rosidl version) is built by its constructor.
"""

import os

from builtin_interfaces.msg import Time

from .timebase import sample_stamp_ns


def _check_fields():
    """What a generated constructor gives ``_check_fields`` when not told (its environment variable)."""
    return os.environ.get('ROS_PYTHON_CHECK_FIELDS', '') == '1'


class MessageBuilder:
    """``build(**fields)``: a ``msg_type`` with every one of its fields given.

    Parameters
    ----------
    msg_type : type
        A generated ROS message class.

    Raises
    ------
    TypeError
        When called without every field of the message, or with one it does not have (named).
    """

    def __init__(self, msg_type):
        self.msg_type = msg_type
        self._fields = tuple(msg_type.get_fields_and_field_types())
        self._bypass = list(getattr(msg_type, '__slots__', ())) == [f'_{f}' for f in self._fields] + ['_check_fields']
        self._check = _check_fields()

    def __call__(self, **values):
        if len(values) != len(self._fields):
            raise self._wrong_fields(values)
        if not self._bypass:
            return self.msg_type(**values)
        msg = object.__new__(self.msg_type)
        msg._check_fields = self._check
        try:
            for name, value in values.items():
                setattr(msg, name, value)
        except AttributeError:
            raise self._wrong_fields(values) from None   # a name that is not a field (slots refuse it)
        return msg

    def _wrong_fields(self, values):
        missing = [f for f in self._fields if f not in values]
        unknown = sorted(set(values) - set(self._fields))
        parts = ([f'missing {", ".join(missing)}'] if missing else []) + \
            ([f'unknown {", ".join(unknown)}'] if unknown else [])
        return TypeError(f'{self.msg_type.__name__} needs every field and no other: {"; ".join(parts)}')


_build_time = MessageBuilder(Time)


def sample_stamp(sample, rate_hz):
    """The builtin_interfaces/Time stamp of control sample ``sample`` at ``rate_hz``
    (:func:`maglev_common.timebase.sample_stamp_ns`), as rclpy's ``Time.to_msg`` would give it."""
    sec, nanosec = divmod(sample_stamp_ns(sample, rate_hz), 1_000_000_000)
    return _build_time(sec=sec, nanosec=nanosec)
