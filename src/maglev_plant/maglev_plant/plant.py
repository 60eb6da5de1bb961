"""The simulated plant as one sampled-data stage: body + scheduled disturbances.

Sample ``k`` is the instant ``t_k = k / control_rate_hz``.  :meth:`Plant.sample`
applies the disturbances in effect at ``t_k`` and measures the body;
:meth:`Plant.advance` holds the coil command for one control period.
"""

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
    """

    def __init__(self, body, control_rate_hz, added_mass=None, torques=None):
        self.body = body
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
        """Hold ``coil_volts`` (V) from the current sample to the next.

        Raises
        ------
        UnphysicalState
            The state left the physical range (a diverged, non-finite state is not
            checked here: see ``body.is_finite``).
        """
        self.body.advance(coil_volts, self.period)
        self.check_physical()

    def check_physical(self):
        """Raise :class:`UnphysicalState` if the body's state is finite but outside the physical range."""
        if self.body.is_finite():
            violation = self.body.physical_violation()
            if violation:
                raise UnphysicalState(violation)
