"""Shared integration of the one-coil plants (the ball of seed 002, the beam of seed 000).

Their state is one coordinate ``x``, its rate ``v`` and the coil current ``i``,
under a coil voltage held for a control period (zero-order hold).  A subclass
gives the physics as ``_derivatives(x, v, i, u) -> (x', v', i')`` and its
:meth:`sample`; this base steps classical RK4 and keeps the interface the
:class:`~maglev_plant.plant.Plant` uses (``position``, ``velocity``,
``coil_volts``, ``added_mass``, ``torques``, ``advance``, ``is_finite``).
"""

import math


class SingleCoilBody:
    """Base of the one-coil plants.

    Parameters
    ----------
    params
        The subclass's parameters; ``params.substeps`` RK4 steps per :meth:`advance`.
    position, current : float
        Initial coordinate and coil current (the rate starts at 0).
    volts : float
        Coil voltage held before the first command.
    unipolar : bool
        The driver cannot reverse the current (``i >= 0`` after every step).
    """

    def __init__(self, params, position, current, volts, unipolar):
        self.p = params
        self.position = [position]
        self.velocity = [0.0]
        self.current = current
        self.coil_volts = [volts]
        self.added_mass = 0.0
        self.torques = [0.0]
        self._unipolar = unipolar

    def _derivatives(self, x, v, i, u):
        raise NotImplementedError

    def advance(self, coil_volts, duration):
        """Hold ``coil_volts`` = ``[u]`` (V) for ``duration`` seconds and integrate (RK4)."""
        self.coil_volts = list(coil_volts)
        u = self.coil_volts[0]
        h = duration / self.p.substeps
        x, v, i = self.position[0], self.velocity[0], self.current
        for _ in range(self.p.substeps):
            k1 = self._derivatives(x, v, i, u)
            k2 = self._derivatives(x + 0.5 * h * k1[0], v + 0.5 * h * k1[1], i + 0.5 * h * k1[2], u)
            k3 = self._derivatives(x + 0.5 * h * k2[0], v + 0.5 * h * k2[1], i + 0.5 * h * k2[2], u)
            k4 = self._derivatives(x + h * k3[0], v + h * k3[1], i + h * k3[2], u)
            x += h / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v += h / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            i += h / 6.0 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
            if self._unipolar and i < 0.0:
                i = 0.0
        self.position, self.velocity, self.current = [x], [v], i

    def is_finite(self):
        """False once the state has overflowed (a diverged simulation)."""
        return all(math.isfinite(s) for s in (self.position[0], self.velocity[0], self.current))

    def stops(self):
        """``(low, high)`` mechanical stops of the coordinate."""
        raise NotImplementedError

    def physical_violation(self):
        """``''``, or why the coordinate is outside the physical range: past a stop by the whole
        stop-to-stop travel (a gap below zero for a gap coordinate)."""
        low, high = self.stops()
        travel = high - low
        bottom = max(0.0, low - travel) if low > 0.0 else low - travel
        x = self.position[0]
        if not bottom <= x <= high + travel:
            return f'the coordinate {x:.6g} is outside the physical range [{bottom:g}, {high + travel:g}]'
        return ''
