"""When a coil command takes effect: the timing contract of the control loop.

A digital controller samples its sensors at tick ``k`` (``t_k = k / rate``) and computes a
command from that sample.  Two contracts for when the command reaches the coils:

``next_tick``
    The command computed from sample ``k`` takes effect exactly at tick ``k + 1`` and is held
    for one period, over ``[t_k+1, t_k+2)``; over ``[t_k, t_k+1)`` the command of sample
    ``k - 1`` is in force.  The computation has a whole period and its latency does not change
    what the plant sees: the loop is one discrete-time system, with a one-period delay that
    the designs include (``x_k+1 = Phi x_k + Gamma u_k-1``).  A command that has not arrived by
    tick ``k + 1`` is a *missed deadline*: the previous command is held one period more and the
    late one is dropped.  This is how real-time rigs fix their computational delay, and the
    contract of the DAQ firmware (docs/hardware.md, "The timing contract").
``on_arrival``
    The command takes effect when it arrives.  In lockstep that is ``t_k`` itself (a command
    computed in zero time, as the seeds' continuous-time simulations assume); on the wall
    clock it is the arrival instant, so what the plant sees depends on the graph's latency
    sample by sample.
"""

from .validation import choice

NEXT_TICK = 'next_tick'
ON_ARRIVAL = 'on_arrival'
ACTUATIONS = (NEXT_TICK, ON_ARRIVAL)


def actuation_mode(field, value):
    """``value`` checked to be one of :data:`ACTUATIONS` (a :class:`ConfigError` naming ``field`` otherwise)."""
    return choice(field, value, ACTUATIONS)


def delay_samples(actuation):
    """Samples of computational delay between a sample and its command taking effect: 1 or 0."""
    return 1 if actuation == NEXT_TICK else 0
