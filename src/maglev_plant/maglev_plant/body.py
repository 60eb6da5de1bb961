"""Nonlinear model of a body held from below a rail by attraction electromagnets.

Coordinates and signs (seed 001, da Costa 2004, sec. 3.1 and fig. 3.3):

* Generalised coordinates ``q``: heave ``z`` (m) first, then angles (rad),
  e.g. roll ``phi``, pitch ``theta`` and torsion ``xi`` for the EMS vehicle.
* ``z`` is an air gap and is positive **downward**: gravity opens it, magnet
  force closes it, ``M z'' = M g - F_z``.
* Small angles: the gap at magnet ``i`` is ``g_i = sum_j G[i][j] q_j`` and the
  gap at sensor ``i`` is ``s_i = sum_j S[i][j] q_j``.  The generalised forces
  follow by virtual work, ``Q = -G^T F`` for upward corner forces ``F``, which
  reproduces the seed's moment equations (3.35)-(3.38).

Forces on the body:

* magnet ``i``: ``F_i = k_v,i (v_i / g_i)^2`` (eq. 3.9) with ``v_i`` the
  power-stage input voltage magnitude; only attractive (``v_i < 0`` gives 0).
  The seed's magnets are iron-core: with ``pole_face_area`` set, the air-gap flux
  density ``B = sqrt(mu_0 F / A)`` of that force (``F = B^2 A / mu_0``, a U core
  with two pole faces of area ``A`` each) saturates smoothly above a knee at 0.8
  of ``saturation_flux_density`` (:func:`saturated_force`), so the force near the
  rail stays finite as in iron, instead of growing as ``1 / g^2`` past any stop.
  Below the knee (every operating point of the seed) the force is eq. 3.9 exactly.
  With the optional coil dynamics (:mod:`maglev_plant.coil`) ``v_i`` is replaced
  by ``k_pot i_i``, the coil current integrated behind the power stage (the
  seed-003 plate: ``F_i = k (i_i / g_i)^2`` with ``k = k_v k_pot^2``);
* gravity on the body and on any added mass (which also adds inertia);
* optional linear stiffness and damping per coordinate (torsional elasticity);
* disturbance torques per coordinate;
* mechanical stops at every magnet: the rest gap (the body sits on its pads on
  the track, gap cannot open past it) and a minimum gap (pole faces on the
  rail), as stiff penalty springs with damping.  With the saturated force the
  rail stop's penetration is at most ``F_sat / contact_stiffness`` (0.03 mm on
  the vehicle; an impact at the fastest speed full command gives from the pads, ~1.4 m/s,
  stays below 0.3 mm with the vehicle's critically damped contact), and :meth:`MagnetSuspendedBody.physical_violation` names a state
  outside the physical range (a gap below zero) should the integration ever leave it.

The model is integrated with fixed-step classical Runge-Kutta (RK4) under a
zero-order hold on the coil voltages (state: coordinates, rates and, with coil
dynamics, the coil currents).
"""

from dataclasses import dataclass, field

import numpy as np

from maglev_common.validation import ConfigError, non_negative, positive, vector

MU_0 = 4e-7 * np.pi   # H/m, permeability of air (seed 001, Annex C)
SATURATION_KNEE = 0.8  # the flux density follows the linear law up to this fraction of saturation


def saturated_force(force, knee_force, saturation_flux, area):
    """Attractive force ``force`` (N, of the linear law) with the iron saturated above ``knee_force``.

    In flux density: ``B = B_lin`` up to the knee ``B_k``, above it
    ``B_k + (B_s - B_k) tanh((B_lin - B_k) / (B_s - B_k))``, continuous with its
    slope at the knee and tending to ``B_s``; the force is ``B^2 A / mu_0``.
    """
    if force <= knee_force:
        return force
    knee = SATURATION_KNEE * saturation_flux
    span = saturation_flux - knee
    flux = knee + span * np.tanh(((force * MU_0 / area) ** 0.5 - knee) / span)
    return float(flux * flux * area / MU_0)


@dataclass
class BodyParameters:
    """Physical parameters of :class:`MagnetSuspendedBody` (SI units).

    Attributes
    ----------
    dof_names : tuple of str
        Names of the generalised coordinates; the first must be the heave.
    mass : float
        Body mass, kg.
    inertias : tuple of float
        Inertia of each angular coordinate (all but heave), kg m^2.
    magnet_geometry : tuple of tuple of float
        ``G``, one row per magnet: ``g_i = G[i] . q``.
    sensor_geometry : tuple of tuple of float
        ``S``, one row per gap sensor / accelerometer corner.
    magnet_kv : tuple of float
        ``k_v`` of each magnet, N m^2 / V^2.
    stiffness, damping : tuple of float
        Linear restoring stiffness (N/m or N m/rad) and damping per
        coordinate; zero for heave.
    rest_gap : float
        Gap at which the body rests on its pads (upper mechanical stop), m.
    min_gap : float
        Gap at which a magnet touches the rail (lower mechanical stop), m.
    contact_stiffness, contact_damping : float
        Penalty contact at a stop, per magnet, N/m and N s/m.
    gravity : float
        m/s^2 (the seed uses 9.807).
    substeps : int
        RK4 steps per :meth:`MagnetSuspendedBody.advance`.
    power_stage_gain : float
        ``k_pot``, V/A (eq. C.3): the static stage's coil current is ``v / k_pot``.
    coils : maglev_plant.coil.CoilParameters, maglev_plant.coil.DriverParameters or None
        Coil electrical dynamics (R-L coils, or first-order current drivers);
        ``None``: the seed's static power stage.
    pole_face_area : float or None
        Area ``A`` of each of a magnet's two pole faces, m^2 (seed 001: a c =
        0.03 x 0.064 m, Annex C); ``None``: no iron saturation.
    saturation_flux_density : float
        Flux density at which the iron saturates, T.
    """

    dof_names: tuple
    mass: float
    inertias: tuple
    magnet_geometry: tuple
    sensor_geometry: tuple
    magnet_kv: tuple
    stiffness: tuple = None
    damping: tuple = None
    rest_gap: float = 7.5e-3
    min_gap: float = 0.5e-3
    contact_stiffness: float = 1.0e8
    contact_damping: float = 1.0e5
    gravity: float = 9.807
    substeps: int = field(default=4)
    power_stage_gain: float = 1.68
    coils: object = None
    pole_face_area: float = None
    saturation_flux_density: float = 1.5

    def __post_init__(self):
        n = len(self.dof_names)
        if n < 1 or self.dof_names[0] != 'heave':
            raise ConfigError('plant.dof_names', 'must start with "heave"')
        self.mass = positive('plant.mass', self.mass, 'kg')
        self.inertias = vector('plant.inertias', self.inertias, n - 1, positive, unit='kg m^2')
        self.magnet_geometry = _matrix('plant.magnet_geometry', self.magnet_geometry, n)
        self.sensor_geometry = _matrix('plant.sensor_geometry', self.sensor_geometry, n)
        self.magnet_kv = vector('plant.magnet_kv', self.magnet_kv, len(self.magnet_geometry),
                                positive, unit='N m^2/V^2')
        zeros = (0.0,) * n
        self.stiffness = vector('plant.stiffness', self.stiffness or zeros, n, non_negative)
        self.damping = vector('plant.damping', self.damping or zeros, n, non_negative)
        if self.stiffness[0] or self.damping[0]:
            raise ConfigError('plant.stiffness[0]', 'heave has no restoring stiffness or damping')
        check_stops(self)
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int) or self.substeps < 1:
            raise ConfigError('plant.substeps', f'{self.substeps!r} must be an integer >= 1')
        self.power_stage_gain = positive('plant.power_stage_gain', self.power_stage_gain, 'V/A')
        if self.pole_face_area is not None:
            self.pole_face_area = positive('plant.pole_face_area', self.pole_face_area, 'm^2')
        self.saturation_flux_density = positive('plant.saturation_flux_density', self.saturation_flux_density, 'T')
        if self.coils is not None and len(self.coils.magnet_kv) != len(self.magnet_geometry):
            raise ConfigError('plant.coils', f'describe {len(self.coils.magnet_kv)} coils for '
                              f'{len(self.magnet_geometry)} magnets')


def check_stops(params):
    """Validate, in place, the stops, penalty contact and gravity shared by the gap-levitated plants."""
    params.rest_gap = positive('plant.rest_gap', params.rest_gap, 'm')
    params.min_gap = positive('plant.min_gap', params.min_gap, 'm')
    if params.min_gap >= params.rest_gap:
        raise ConfigError('plant.min_gap', f'must be below plant.rest_gap ({params.rest_gap:g} m)')
    params.contact_stiffness = positive('plant.contact_stiffness', params.contact_stiffness, 'N/m')
    params.contact_damping = non_negative('plant.contact_damping', params.contact_damping, 'N s/m')
    params.gravity = positive('plant.gravity', params.gravity, 'm/s^2')


def _matrix(field_name, rows, columns):
    if not rows:
        raise ConfigError(field_name, 'needs at least one row')
    return tuple(vector(f'{field_name}[{i}]', row, columns) for i, row in enumerate(rows))


def four_corner_geometry(lateral, longitudinal, dofs=('heave', 'roll', 'pitch', 'torsion')):
    """Corner rows of ``G`` (or ``S``) for the four-corner EMS vehicle of seed 001.

    Corner sign table (notes sec. 1.2, from eqs. 3.13/3.14/3.38 and 3.45/3.48/3.52)::

        corner  roll  pitch  torsion
          1      -1    +1     -1
          2      -1    -1     +1
          3      +1    -1     -1
          4      +1    +1     +1

    Parameters
    ----------
    lateral : float
        Half-spacing across the vehicle, m (magnets: B = 0.1575; sensors: b/2).
    longitudinal : float
        Half-spacing along the vehicle, m (magnets: L = 0.2565; sensors: l/2).
    dofs : sequence of str
        Which coordinates the body has (``torsion`` may be omitted).
    """
    signs = {'roll': (-1, -1, 1, 1), 'pitch': (1, -1, -1, 1), 'torsion': (-1, 1, -1, 1)}
    arm = {'roll': lateral, 'pitch': longitudinal, 'torsion': lateral}
    rows = []
    for corner in range(4):
        row = [1.0]
        for dof in dofs[1:]:
            if dof not in signs:
                raise ConfigError('plant.dof_names', f'{dof!r} is not one of roll, pitch, torsion')
            row.append(signs[dof][corner] * arm[dof])
        rows.append(tuple(row))
    return tuple(rows)


@dataclass
class BodySample:
    """Everything measurable about the body at one instant (SI units)."""

    position: tuple
    velocity: tuple
    magnet_gaps: tuple
    sensor_gaps: tuple
    sensor_accelerations: tuple
    magnet_forces: tuple
    at_stop: tuple
    coil_currents: tuple


class MagnetSuspendedBody:
    """State and integration of the body; see the module docstring for the equations.

    Parameters
    ----------
    params : BodyParameters
    position : sequence of float, optional
        Initial generalised coordinates (default: resting, all gaps at the rest gap).
    coil_volts : sequence of float, optional
        Coil voltages held before the first command, V (default: the voltages
        that balance gravity at ``position``).
    """

    def __init__(self, params, position=None, coil_volts=None):
        self.p = params
        n = len(params.dof_names)
        self._n = n
        self._m = len(params.magnet_geometry)
        self._columns = tuple(zip(*params.magnet_geometry))
        if position is None:
            position = (params.rest_gap,) + (0.0,) * (n - 1)
        self.position = list(vector('plant.initial_position', position, n))
        self.velocity = [0.0] * n
        self.added_mass = 0.0
        self.torques = [0.0] * n
        if coil_volts is None:
            coil_volts = self.equilibrium_volts()
        self.coil_volts = list(vector('plant.initial_coil_volts', coil_volts, self._m))
        self._coils = params.coils.dynamics() if params.coils is not None else None
        area = params.pole_face_area
        # The force at the saturation knee (inf: no saturation).
        self._knee_force = float('inf') if area is None else \
            (SATURATION_KNEE * params.saturation_flux_density) ** 2 * area / MU_0
        # Coil currents (A) with coil dynamics, starting settled; [] with the static stage.
        self.currents = self._coils.settled_currents(self.coil_volts) if self._coils else []

    # -- kinematics -------------------------------------------------------------
    @staticmethod
    def _rows_dot(rows, q):
        return [sum(r * x for r, x in zip(row, q)) for row in rows]

    def equilibrium_volts(self):
        """Coil voltages whose forces balance gravity at the current position, V.

        The corner forces are the minimum-norm solution of ``G^T F = [M g, 0, ...]``.
        """
        p = self.p
        weight = (p.mass + self.added_mass) * p.gravity
        rhs = np.zeros(self._n)
        rhs[0] = weight
        forces = np.linalg.lstsq(np.array(p.magnet_geometry).T, rhs, rcond=None)[0]
        gaps = self._rows_dot(p.magnet_geometry, self.position)
        return [g * (max(f, 0.0) / kv) ** 0.5 for g, f, kv in zip(gaps, forces, p.magnet_kv)]

    # -- dynamics ---------------------------------------------------------------
    def _corner_forces(self, q, qd, volts):
        """Magnet forces and total upward corner forces (magnet + stop contact), N."""
        p = self.p
        rest, low = p.rest_gap, p.min_gap
        k_c, c_c, floor = p.contact_stiffness, p.contact_damping, 0.1 * p.min_gap
        knee = self._knee_force
        magnet, total = [], []
        for row, kv, v in zip(p.magnet_geometry, p.magnet_kv, volts):
            gap = gap_rate = 0.0
            for r, x, xd in zip(row, q, qd):
                gap += r * x
                gap_rate += r * xd
            f = kv * (v / (gap if gap > floor else floor)) ** 2 if v > 0.0 else 0.0
            if f > knee:
                f = saturated_force(f, knee, p.saturation_flux_density, p.pole_face_area)
            contact = 0.0
            if gap > rest:
                contact = k_c * (gap - rest) + c_c * gap_rate
                contact = contact if contact > 0.0 else 0.0
            elif gap < low:
                contact = k_c * (gap - low) + c_c * gap_rate
                contact = contact if contact < 0.0 else 0.0
            magnet.append(f)
            total.append(f + contact)
        return magnet, total

    def _accelerations(self, q, qd, drive):
        """Generalised accelerations under the magnet drive volts ``drive`` (V or k_pot i)."""
        p = self.p
        _, upward = self._corner_forces(q, qd, drive)
        mass = p.mass + self.added_mass
        qdd = []
        for j, column in enumerate(self._columns):
            generalised = self.torques[j] - p.stiffness[j] * q[j] - p.damping[j] * qd[j]
            for g, f in zip(column, upward):
                generalised -= g * f
            qdd.append((generalised + mass * p.gravity) / mass if j == 0 else generalised / p.inertias[j - 1])
        return qdd

    def _drive(self, currents, volts):
        return self._coils.drive_volts(currents) if self._coils else volts

    def _derivatives(self, q, qd, currents, volts):
        """``(qdd, di/dt)`` at a state; ``di/dt`` is [] with the static power stage."""
        if not self._coils:
            return self._accelerations(q, qd, volts), []
        rows = self.p.magnet_geometry
        rates = self._coils.current_rates(currents, volts, self._rows_dot(rows, q), self._rows_dot(rows, qd),
                                          0.1 * self.p.min_gap)
        return self._accelerations(q, qd, self._coils.drive_volts(currents)), rates

    def advance(self, coil_volts, duration):
        """Hold ``coil_volts`` (V) for ``duration`` seconds and integrate (RK4)."""
        self.coil_volts = list(coil_volts)
        h = duration / self.p.substeps
        q, qd, c, v = self.position, self.velocity, self.currents, self.coil_volts

        def step(x, dx, scale):
            return [a + scale * b for a, b in zip(x, dx)]
        for _ in range(self.p.substeps):
            a1, r1 = self._derivatives(q, qd, c, v)
            q2, qd2, c2 = step(q, qd, 0.5 * h), step(qd, a1, 0.5 * h), step(c, r1, 0.5 * h)
            a2, r2 = self._derivatives(q2, qd2, c2, v)
            q3, qd3, c3 = step(q, qd2, 0.5 * h), step(qd, a2, 0.5 * h), step(c, r2, 0.5 * h)
            a3, r3 = self._derivatives(q3, qd3, c3, v)
            q4, qd4, c4 = step(q, qd3, h), step(qd, a3, h), step(c, r3, h)
            a4, r4 = self._derivatives(q4, qd4, c4, v)
            q = [x + h / 6.0 * (d1 + 2 * d2 + 2 * d3 + d4)
                 for x, d1, d2, d3, d4 in zip(q, qd, qd2, qd3, qd4)]
            qd = [x + h / 6.0 * (d1 + 2 * d2 + 2 * d3 + d4)
                  for x, d1, d2, d3, d4 in zip(qd, a1, a2, a3, a4)]
            c = [max(x + h / 6.0 * (d1 + 2 * d2 + 2 * d3 + d4), 0.0)
                 for x, d1, d2, d3, d4 in zip(c, r1, r2, r3, r4)]
        self.position, self.velocity, self.currents = q, qd, c

    def is_finite(self):
        """False once the state has overflowed (a diverged simulation)."""
        return all(np.isfinite(self.position)) and all(np.isfinite(self.velocity))

    def physical_violation(self):
        """``''``, or what puts the state outside the physical range: a magnet gap below zero (through
        the rail) or wider than the rest gap by the whole stop-to-stop travel (through the pads)."""
        p = self.p
        high = 2.0 * p.rest_gap - p.min_gap
        for i, gap in enumerate(self._rows_dot(p.magnet_geometry, self.position)):
            if not 0.0 <= gap <= high:
                return (f'magnet {i + 1} gap {gap * 1e3:.3f} mm is outside the physical range '
                        f'[0, {high * 1e3:g}] mm (through the {"rail" if gap < 0.0 else "pads"})')
        return ''

    def sample(self):
        """Measure the body now, with the coil voltages currently held.

        Accelerations are the left limit at this instant: the body is still
        under the previous command, which is what an A/D converter sampling at
        this instant sees.
        """
        p = self.p
        q, qd = self.position, self.velocity
        drive = self._drive(self.currents, self.coil_volts)
        magnet, _ = self._corner_forces(q, qd, drive)
        qdd = self._accelerations(q, qd, drive)
        gaps = self._rows_dot(p.magnet_geometry, q)
        return BodySample(
            position=tuple(q),
            velocity=tuple(qd),
            magnet_gaps=tuple(gaps),
            sensor_gaps=tuple(self._rows_dot(p.sensor_geometry, q)),
            sensor_accelerations=tuple(self._rows_dot(p.sensor_geometry, qdd)),
            magnet_forces=tuple(magnet),
            at_stop=tuple(g >= p.rest_gap or g <= p.min_gap for g in gaps),
            coil_currents=tuple(self.currents) if self._coils else
            tuple(max(v, 0.0) / p.power_stage_gain for v in self.coil_volts),
        )
