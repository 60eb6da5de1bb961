"""The simulated plant as one sampled-data stage: body + scheduled disturbances.

Sample ``k`` is the instant ``t_k = k / control_rate_hz``.  :meth:`Plant.sample`
applies the disturbances in effect at ``t_k`` and measures the body;
:meth:`Plant.advance` takes the coil command computed from sample ``k`` and integrates
the body to ``t_k+1``.  When that command takes effect is the plant's ``actuation``
(:mod:`maglev_common.actuation`): over ``[t_k, t_k+1)`` (``on_arrival``, the command
computed in zero time), or over ``[t_k+1, t_k+2)`` (``next_tick``: a digital loop's
computational delay of one period, the body held on the previous sample's command
meanwhile).
"""

from maglev_common.actuation import NEXT_TICK, actuation_mode
from maglev_common.schedule import StepSchedule
from maglev_common.validation import ConfigError, positive


class UnphysicalState(RuntimeError):
    """The integrated state left the physical range (e.g. a gap below zero): a failure of the model,
    never a result."""


class Plant:
    """Sampled plant: a :class:`~maglev_plant.body.MagnetSuspendedBody` and its disturbances.

    Parameters
    ----------
    body : MagnetSuspendedBody
    control_rate_hz : float
        Rate of the coil commands, Hz; the body is integrated with
        ``body.p.substeps`` RK4 steps per control period.
    added_mass : StepSchedule, optional
        Mass added to the body over time, kg (weight and inertia).
    torques : dict of str to StepSchedule, optional
        Disturbance torque (N m) or force (N, heave: positive downward) per
        coordinate name.
    actuation : str
        ``'on_arrival'`` or ``'next_tick'`` (see the module docstring); with ``next_tick``
        the command in force over the first period is the body's initial coil voltage.
    """

    def __init__(self, body, control_rate_hz, added_mass=None, torques=None, actuation='on_arrival'):
        self.body = body
        self.actuation = actuation_mode('plant.actuation', actuation)
        self._next = list(body.coil_volts)   # next_tick: the command that takes effect at the next tick
        self.rate = positive('plant.control_rate_hz', control_rate_hz, 'Hz')
        self.period = 1.0 / self.rate
        self.added_mass = added_mass or StepSchedule('plant.added_mass')
        names = body.p.dof_names
        self._torques = []
        for name, schedule in (torques or {}).items():
            if name not in names:
                raise ConfigError(f'plant.torques.{name}', f'unknown coordinate; the body has {", ".join(names)}')
            self._torques.append((names.index(name), schedule))

    @property
    def torque_schedules(self):
        """``[(coordinate index, StepSchedule)]`` of the disturbance torques."""
        return list(self._torques)

    def time(self, k):
        """Time of sample ``k``, s."""
        return k / self.rate

    def sample(self, k):
        """Measure the body at sample ``k``, then apply the disturbances from ``t_k`` on.

        The measurement is the left limit at ``t_k`` (previous command, previous
        disturbances); a step at ``t_k`` acts over ``[t_k, t_k+1)``.
        """
        t = self.time(k)
        measured = self.body.sample()
        self.body.added_mass = self.added_mass.value_at(t)
        for index, schedule in self._torques:
            self.body.torques[index] = schedule.value_at(t)
        return measured

    def advance(self, coil_volts):
        """Take the command of the current sample, ``coil_volts`` (V), and integrate to the next
        sample: holding it (``on_arrival``), or holding the previous sample's command while this
        one waits for the next tick (``next_tick``).

        Raises
        ------
        UnphysicalState
            The state left the physical range (a diverged, non-finite state is not
            checked here: see ``body.is_finite``).
        """
        if self.actuation == NEXT_TICK:
            coil_volts, self._next = self._next, list(coil_volts)
        self.body.advance(coil_volts, self.period)
        self.check_physical()

    def check_physical(self):
        """Raise :class:`UnphysicalState` if the body's state is finite but outside the physical range."""
        if self.body.is_finite():
            violation = self.body.physical_violation()
            if violation:
                raise UnphysicalState(violation)
