"""Actuator command allocation of seed 001 ("Comando de Atuadores", sec. 3.3, Annex D).

From per-DOF efforts to one voltage per coil:

1. efforts to corner forces.  Rigid body, 3 DOF: the min-max optimisation of
   sec. 3.3.2 (:class:`MinMaxAllocation`).  Non-rigid, 4 DOF (eq. 3.41, the exact inverse
   of eqs. 3.35-3.38)::

       F1 = (Fz + Mx/B - My/L + Mt/B) / 4
       F2 = (Fz + Mx/B + My/L - Mt/B) / 4
       F3 = (Fz - Mx/B + My/L + Mt/B) / 4
       F4 = (Fz - Mx/B - My/L - Mt/B) / 4

   (the printed right-hand vector of 3.41 is misprinted, erratum 7; the
   expansion and the Pascal code are the above).  Computed here as
   ``F = W^-1 [Fz, Mx, My, Mt]`` with ``W = diag(1, -1, -1, -1) G^T`` (the
   efforts are the resultants of the upward corner forces), which is that
   matrix for the vehicle's magnet geometry ``G``.  SISO corners (sec.
   3.3.4): each corner controller's effort is its magnet's force
   (:class:`PassThroughAllocation`).
2. the inverse force law (eq. 3.10) with the *measured* gaps,
   ``v_i = z_i sqrt(F_i / k_v,i)``, limited to ``0..v_max`` (5 V).

A negative requested force cannot be produced by an attraction magnet.  The
seed's code takes ``abs(F_i)`` (it then pulls when asked to push); this
module clamps it to 0 by default, which is the physically safe choice, and
offers the code's behaviour as ``negative_force='abs'``.
"""

import math

import numpy as np

from maglev_common.validation import ConfigError, choice, positive, vector


def effort_to_force_matrix(magnet_geometry):
    """Matrix ``W^-1`` mapping efforts to upward corner forces (eq. 3.41).

    The efforts are ``e = W F`` with ``W = diag(1, -1, ..., -1) G^T``: the heave
    effort is the total lift ``sum F`` and the moments are the generalised
    forces ``-G[:, j]^T F`` of eqs. 3.36-3.38.
    """
    g = np.array(magnet_geometry, dtype=float)
    signs = np.array([1.0] + [-1.0] * (g.shape[1] - 1))
    w = signs[:, None] * g.T
    if g.shape[0] != g.shape[1]:
        raise ConfigError('allocation.magnet_geometry',
                          f'exact inverse needs as many magnets as DOFs, got {g.shape[0]} and {g.shape[1]}')
    return tuple(tuple(float(x) for x in row) for row in np.linalg.inv(w))


class _Allocation:
    """Shared inverse force law: forces (from the subclass) to limited coil voltages."""

    def __init__(self, efforts, magnet_kv, max_volts, negative_force, coils=4):
        self.efforts = efforts
        self.magnet_kv = vector('allocation.magnet_kv', magnet_kv, coils, positive, unit='N m^2/V^2')
        self.max_volts = positive('allocation.max_volts', max_volts, 'V')
        self.negative_force = choice('allocation.negative_force', negative_force, ('clamp', 'abs'))

    def volts(self, efforts, gaps):
        """Coil voltages (V) for the efforts and the measured gaps (m)."""
        if len(efforts) != self.efforts or len(gaps) != len(self.magnet_kv):
            raise ConfigError('allocation.inputs', f'expected {self.efforts} efforts and {len(self.magnet_kv)} '
                                                   f'gaps, got {len(efforts)} and {len(gaps)}')
        commands = []
        clamp = self.negative_force == 'clamp'
        for force, gap, kv in zip(self.forces(efforts), gaps, self.magnet_kv):
            if force < 0.0:
                force = 0.0 if clamp else -force
            v = abs(gap) * math.sqrt(force / kv)
            commands.append(v if v < self.max_volts else self.max_volts)
        return commands


class ExactInverseAllocation(_Allocation):
    """Exact-inverse allocation, then the inverse force law: the non-rigid vehicle (4 DOF, eq. 3.41),
    or the seed-003 plate's decoupling ``F = T^-T [F_z, M_phi, M_theta]`` (3 points, 3 DOF).

    Parameters
    ----------
    magnet_geometry : sequence of sequence of float
        ``G`` of the magnets for the controlled coordinates (square).
    magnet_kv : sequence of float
        ``k_v`` the controller assumes for each magnet, N m^2/V^2 (Table C.4).
    max_volts : float
        Command limit, V (seed: 5 V).
    negative_force : {'clamp', 'abs'}
        What to do with a negative force request (see module docstring).
    """

    def __init__(self, magnet_geometry, magnet_kv, max_volts=5.0, negative_force='clamp'):
        self.matrix = effort_to_force_matrix(magnet_geometry)
        super().__init__(len(self.matrix), magnet_kv, max_volts, negative_force, coils=len(self.matrix))

    def forces(self, efforts):
        """Corner forces (N) for the efforts ``[Fz (N), Mx, My, ... (N m)]``."""
        return [sum(m * e for m, e in zip(row, efforts)) for row in self.matrix]


class MinMaxAllocation(_Allocation):
    """Rigid-body (3-DOF) allocation of sec. 3.3.2: admissible efforts, min-max forces, force law.

    Parameters
    ----------
    lateral, longitudinal : float
        B and L, m.
    magnet_kv, max_volts, negative_force
        As :class:`ExactInverseAllocation`.
    """

    def __init__(self, lateral, longitudinal, magnet_kv, max_volts=5.0, negative_force='clamp'):
        self.lateral = positive('allocation.magnet_lateral', lateral, 'm')
        self.longitudinal = positive('allocation.magnet_longitudinal', longitudinal, 'm')
        super().__init__(3, magnet_kv, max_volts, negative_force)

    def forces(self, efforts):
        """Corner forces (N) for the efforts ``[Fz (N), Mx, My (N m)]``."""
        b, l = self.lateral, self.longitudinal
        return min_max_forces(*admissible_rigid_efforts(*efforts, b, l), b, l)


class PassThroughAllocation(_Allocation):
    """SISO allocation of sec. 3.3.4: corner controller ``i`` commands magnet ``i`` directly.

    Parameters
    ----------
    magnet_kv, max_volts, negative_force
        As :class:`ExactInverseAllocation`.
    """

    def __init__(self, magnet_kv, max_volts=5.0, negative_force='clamp'):
        super().__init__(4, magnet_kv, max_volts, negative_force)

    def forces(self, efforts):
        """Corner forces (N): the efforts ``[F1, F2, F3, F4]`` themselves."""
        return efforts


class DirectVoltage:
    """Efforts that are coil voltages (seeds 000, 002, 003): each limited to ``0..max_volts``, no force law.

    Parameters
    ----------
    max_volts : float
        Command limit, V.
    dofs : sequence of str
        The efforts, in order.
    coils : sequence of str
        The coils (their gap names), in order.  With as many efforts as coils the
        efforts drive the coils in order (the ball's ``heave`` drives ``gap_1``);
        with fewer, every effort must be named after its coil's gap and a coil
        without one is off, 0 V (the seed-003 plate with one point levitating,
        the other magnets off).
    """

    def __init__(self, max_volts, dofs=('heave',), coils=('gap_1',)):
        self.max_volts = positive('allocation.max_volts', max_volts, 'V')
        dofs, coils = list(dofs), list(coils)
        if len(dofs) == len(coils):
            self._slots = list(range(len(coils)))
        elif len(dofs) < len(coils) and all(d in coils for d in dofs) and len(set(dofs)) == len(dofs):
            self._slots = [coils.index(d) for d in dofs]
        else:
            raise ConfigError('allocation.dofs', f'{dofs}: direct drives one coil per effort; with fewer efforts '
                                                 f'than coils each must name its coil in {coils}')
        self.efforts = len(dofs)
        self._coils = len(coils)

    def volts(self, efforts, gaps=None):
        """Coil voltages for the efforts (the gaps are accepted for the common interface)."""
        if len(efforts) != self.efforts:
            raise ConfigError('allocation.inputs', f'expected {self.efforts} efforts (coil voltages), '
                                                   f'got {len(efforts)}')
        out = [0.0] * self._coils
        top = self.max_volts
        for slot, v in zip(self._slots, efforts):
            out[slot] = 0.0 if v < 0.0 else top if v > top else v
        return out


def min_max_forces(fz, mx, my, lateral, longitudinal):
    """Rigid-body allocation of sec. 3.3.2: the four forces with the smallest maximum.

    Solves ``F1+F2+F3+F4 = Fz``, ``(F1+F2-F3-F4) B = Mx``, ``(-F1+F2+F3-F4) L = My``,
    ``F_i >= 0`` for the free force ``F4`` that minimises ``max F_i`` (eqs.
    3.17-3.34, Fig. 3.8): ``F4 = clip((b3 + b4) / 2, b1, b2)``.  The request must
    be admissible (:func:`admissible_rigid_efforts`).  Plain Python that numba can compile:
    the vehicle's compiled loop (``maglev_bringup.simulate.compiled_loop``) runs this very function.
    """
    u, w = mx / lateral, my / longitudinal
    a1 = 0.5 * (fz - w)
    a2 = 0.5 * (u + w)
    a3 = 0.5 * (fz - u)
    b1, b2 = max(0.0, -a2), min(a1, a3)
    b3, b4 = max(a1, a3), min(0.0, -a2)
    f4 = min(max(0.5 * (b3 + b4), b1), b2)
    return a1 - f4, a2 + f4, a3 - f4, f4


def admissible_rigid_efforts(fz, mx, my, lateral, longitudinal):
    """The nearest efforts that four attraction-only magnets can produce (the seed's limit functions).

    Exact condition (docs/seeds/001_costa_vehicle.md sec. 4; the text's 3.23 is stricter than needed):
    ``Fz >= 0``, ``|Mx/B| <= Fz`` and ``|My/L| <= Fz``.  The seed does not print its
    ``limite_Fz/Mx/My``; here ``Fz`` is clamped at 0 and each moment is clipped to
    the admissible band, which keeps lift first.
    """
    fz = fz if fz > 0.0 else 0.0
    limit_x, limit_y = fz * lateral, fz * longitudinal
    mx = -limit_x if mx < -limit_x else limit_x if mx > limit_x else mx
    my = -limit_y if my < -limit_y else limit_y if my > limit_y else my
    return fz, mx, my
