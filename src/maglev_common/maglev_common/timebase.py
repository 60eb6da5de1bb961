"""Sample instants as ROS stamps, computed one way everywhere.

Sample ``k`` of a run at ``rate`` Hz is stamped ``round(k * 1e9 / rate)`` ns.
Nodes read the time of a sample back from its header stamp with
:func:`stamp_seconds`; the no-ROS closed loop uses the same two functions, so
both see bit-identical times and schedules switch on the same sample.
"""


def sample_stamp_ns(k, rate_hz):
    """Stamp of sample ``k`` in integer nanoseconds."""
    return round(k * 1e9 / rate_hz)


def stamp_seconds(sec, nanosec):
    """Seconds from a ``builtin_interfaces/Time`` split (sec, nanosec)."""
    return sec + nanosec * 1e-9


def split_ns(ns):
    """``(sec, nanosec)`` of an integer nanosecond stamp."""
    return ns // 1_000_000_000, ns % 1_000_000_000
