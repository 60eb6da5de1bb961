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

The equations are numba-compiled functions on arrays (``@njit(cache=True)``:
:func:`magnet_forces`, :func:`accelerations`, :func:`advance_rk4`,
:func:`measure`), compiled once per machine into numba's cache next to this
module; :class:`MagnetSuspendedBody` holds the state and the constants and calls
them.  The plant node and the no-ROS closed loop use the same functions, so the
two stay identical sample for sample.
"""

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from maglev_common.validation import ConfigError, non_negative, positive, vector

from .coil import STATIC_STAGE, current_rates, settled_currents

MU_0 = 4e-7 * np.pi   # H/m, permeability of air (seed 001, Annex C)
SATURATION_KNEE = 0.8  # the flux density follows the linear law up to this fraction of saturation
#: The force laws take a gap below this fraction of the contact gap (``min_gap``) as that: the law
#: k (i/g)^2 is singular at g = 0, and the contact holds the body well above the floor.
GAP_FLOOR_FRACTION = 0.1


@njit(cache=True)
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
    flux = knee + span * np.tanh((np.sqrt(force * MU_0 / area) - knee) / span)
    return flux * flux * area / MU_0


#: Positions in the contact and saturation constants of :func:`magnet_forces`.
REST_GAP, MIN_GAP, CONTACT_STIFFNESS, CONTACT_DAMPING, GAP_FLOOR, KNEE_FORCE, SATURATION_FLUX, POLE_AREA = range(8)


@njit(cache=True)
def magnet_forces(geometry, kv, q, qd, drive, contact):
    """``(magnet, upward)``: each magnet's force and the total upward force at each magnet
    (magnet + stop contact), N.

    ``geometry`` is ``G`` (m x n), ``kv`` N m^2/V^2, ``q``/``qd`` the coordinates and rates,
    ``drive`` the force law's volts (``v`` or ``k_pot i``), ``contact`` the constants indexed by
    :data:`REST_GAP` ... :data:`POLE_AREA` (a gap below ``GAP_FLOOR`` is taken as it in the force law).
    """
    m, n = geometry.shape
    rest, low, k_c, c_c = contact[REST_GAP], contact[MIN_GAP], contact[CONTACT_STIFFNESS], contact[CONTACT_DAMPING]
    floor, knee = contact[GAP_FLOOR], contact[KNEE_FORCE]
    magnet, upward = np.empty(m), np.empty(m)
    for i in range(m):
        gap = gap_rate = 0.0
        for j in range(n):
            gap += geometry[i, j] * q[j]
            gap_rate += geometry[i, j] * qd[j]
        v = drive[i]
        f = 0.0
        if v > 0.0:
            ratio = v / (gap if gap > floor else floor)
            f = kv[i] * ratio * ratio
        if f > knee:
            f = saturated_force(f, knee, contact[SATURATION_FLUX], contact[POLE_AREA])
        push = 0.0
        if gap > rest:
            push = max(k_c * (gap - rest) + c_c * gap_rate, 0.0)
        elif gap < low:
            push = min(k_c * (gap - low) + c_c * gap_rate, 0.0)
        magnet[i] = f
        upward[i] = f + push
    return magnet, upward


@njit(cache=True)
def accelerations(geometry, kv, q, qd, drive, contact, mass, gravity, inertias, stiffness, damping, torques):
    """Generalised accelerations (m/s^2 heave, rad/s^2 angles) under the drive volts ``drive``:
    ``Q = torques - K q - D qd - G^T F_up`` with gravity ``mass g`` on the heave; ``inertias`` has
    one entry per angle."""
    _, upward = magnet_forces(geometry, kv, q, qd, drive, contact)
    m, n = geometry.shape
    qdd = np.empty(n)
    for j in range(n):
        generalised = torques[j] - stiffness[j] * q[j] - damping[j] * qd[j]
        for i in range(m):
            generalised -= geometry[i, j] * upward[i]
        qdd[j] = (generalised + mass * gravity) / mass if j == 0 else generalised / inertias[j - 1]
    return qdd


@njit(cache=True)
def rows_dot(rows, x):
    """``rows @ x`` as plain loops (no BLAS call for a 4 x 4 product)."""
    out = np.zeros(rows.shape[0])
    for i in range(rows.shape[0]):
        for j in range(rows.shape[1]):
            out[i] += rows[i, j] * x[j]
    return out


@njit(cache=True)
def finite_state(q, qd):
    """True while every coordinate and rate is finite (not a diverged integration)."""
    for j in range(q.shape[0]):
        if not (np.isfinite(q[j]) and np.isfinite(qd[j])):
            return False
    return True


@njit(cache=True)
def drive_volts(model, coil, currents, volts):
    """The force law's volts: ``volts`` with the static stage, else ``k_pot i``."""
    return volts if model == STATIC_STAGE else coil[0] * currents


@njit(cache=True)
def advance_rk4(q, qd, c, volts, duration, substeps, geometry, kv, contact, mass, gravity, inertias,
                stiffness, damping, torques, model, coil, kf):
    """``(q, qd, c)`` after ``duration`` s of ``substeps`` RK4 steps under the held ``volts`` (V);
    ``c`` (coil currents, A; empty with the static stage) is kept >= 0."""
    h = duration / substeps
    floor = contact[GAP_FLOOR]
    dynamic = model != STATIC_STAGE

    def rates(q, qd, c):
        qdd = accelerations(geometry, kv, q, qd, drive_volts(model, coil, c, volts), contact, mass, gravity,
                            inertias, stiffness, damping, torques)
        if not dynamic:
            return qdd, c
        return qdd, current_rates(model, coil, kf, c, volts, rows_dot(geometry, q), rows_dot(geometry, qd), floor)
    for _ in range(substeps):
        a1, r1 = rates(q, qd, c)
        qd2 = qd + 0.5 * h * a1
        a2, r2 = rates(q + 0.5 * h * qd, qd2, c + 0.5 * h * r1)
        qd3 = qd + 0.5 * h * a2
        a3, r3 = rates(q + 0.5 * h * qd2, qd3, c + 0.5 * h * r2)
        qd4 = qd + h * a3
        a4, r4 = rates(q + h * qd3, qd4, c + h * r3)
        q = q + h / 6.0 * (qd + 2.0 * qd2 + 2.0 * qd3 + qd4)
        qd = qd + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        if dynamic:
            c = np.maximum(c + h / 6.0 * (r1 + 2.0 * r2 + 2.0 * r3 + r4), 0.0)
    return q, qd, c


@njit(cache=True)
def measure(q, qd, c, volts, geometry, sensors, kv, contact, mass, gravity, inertias, stiffness, damping,
            torques, model, coil):
    """``(magnet gaps, sensor gaps, sensor accelerations, magnet forces, at stop)`` at the state, under
    the held ``volts``: accelerations are the left limit, under the previous command."""
    drive = drive_volts(model, coil, c, volts)
    magnet, _ = magnet_forces(geometry, kv, q, qd, drive, contact)
    qdd = accelerations(geometry, kv, q, qd, drive, contact, mass, gravity, inertias, stiffness, damping, torques)
    gaps = rows_dot(geometry, q)
    at_stop = (gaps >= contact[REST_GAP]) | (gaps <= contact[MIN_GAP])
    return gaps, rows_dot(sensors, q), rows_dot(sensors, qdd), magnet, at_stop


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

    The state is held as float64 arrays: :attr:`position` (coordinates, m and rad),
    :attr:`velocity` and :attr:`currents` (A, empty with the static power stage);
    :attr:`coil_volts` (V, a list) is the command held, :attr:`added_mass` (kg) and
    :attr:`torques` (per coordinate, N or N m) the disturbances in effect.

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
        self._geometry = np.array(params.magnet_geometry, dtype=float)
        self._sensors = np.array(params.sensor_geometry, dtype=float)
        self._kv = np.array(params.magnet_kv, dtype=float)
        self._inertias = np.array(params.inertias, dtype=float)
        self._stiffness = np.array(params.stiffness, dtype=float)
        self._damping = np.array(params.damping, dtype=float)
        area = params.pole_face_area
        # The force at the saturation knee (inf: no saturation).
        knee = np.inf if area is None else (SATURATION_KNEE * params.saturation_flux_density) ** 2 * area / MU_0
        self._contact = np.array([params.rest_gap, params.min_gap, params.contact_stiffness, params.contact_damping,
                                  GAP_FLOOR_FRACTION * params.min_gap, knee, params.saturation_flux_density, area or 1.0])
        if params.coils is None:
            self._model, self._coil, self._kf = STATIC_STAGE, np.zeros(1), np.zeros(0)
        else:
            self._model, self._coil, self._kf = params.coils.kernel()
        if position is None:
            position = (params.rest_gap,) + (0.0,) * (n - 1)
        self.position = np.array(vector('plant.initial_position', position, n), dtype=float)
        self.velocity = np.zeros(n)
        self.added_mass = 0.0
        self.torques = np.zeros(n)
        if coil_volts is None:
            coil_volts = self.equilibrium_volts()
        self.coil_volts = vector('plant.initial_coil_volts', coil_volts, self._m)
        # Coil currents (A) with coil dynamics, starting settled; empty with the static stage.
        self.currents = settled_currents(self._volts, self._coil) if self._model != STATIC_STAGE else np.zeros(0)

    def restart(self, position, velocity, coil_volts):
        """Put the body at ``position`` (coordinates, m and rad) moving at ``velocity`` under ``coil_volts``
        (V) held, the coil currents settled at them (with coil dynamics): a replay's initial state."""
        self.position = np.array(vector('plant.position', position, self._n), dtype=float)
        self.velocity = np.array(vector('plant.velocity', velocity, self._n), dtype=float)
        self.coil_volts = vector('plant.coil_volts', coil_volts, self._m)
        if self._model != STATIC_STAGE:
            self.currents = settled_currents(self._volts, self._coil)

    def equilibrium_volts(self):
        """Coil voltages whose forces balance gravity at the current position, V.

        The corner forces are the minimum-norm solution of ``G^T F = [M g, 0, ...]``.
        """
        p = self.p
        rhs = np.zeros(self._n)
        rhs[0] = (p.mass + self.added_mass) * p.gravity
        forces = np.linalg.lstsq(self._geometry.T, rhs, rcond=None)[0]
        gaps = self._geometry @ self.position
        return [float(g * (max(f, 0.0) / kv) ** 0.5) for g, f, kv in zip(gaps, forces, p.magnet_kv)]

    @property
    def coil_volts(self):
        """The coil voltages held, V (a list)."""
        return self._coil_volts

    @coil_volts.setter
    def coil_volts(self, volts):
        self._coil_volts = [float(v) for v in volts]
        self._volts = np.array(self._coil_volts)

    def forces(self, q, qd, drive):
        """``(magnet, upward)`` forces at each magnet (N) at coordinates ``q``, rates ``qd`` under the force
        law's volts ``drive`` (:func:`magnet_forces`)."""
        return magnet_forces(self._geometry, self._kv, np.asarray(q, dtype=float), np.asarray(qd, dtype=float),
                             np.asarray(drive, dtype=float), self._contact)

    def accelerations(self, q, qd, drive):
        """Generalised accelerations at ``q``, ``qd`` under the force law's volts ``drive`` (:func:`accelerations`)."""
        return accelerations(self._geometry, self._kv, np.asarray(q, dtype=float), np.asarray(qd, dtype=float),
                             np.asarray(drive, dtype=float), self._contact, self.p.mass + self.added_mass,
                             self.p.gravity, self._inertias, self._stiffness, self._damping, self.torques)

    def advance(self, coil_volts, duration):
        """Hold ``coil_volts`` (V) for ``duration`` seconds and integrate (RK4)."""
        self.coil_volts = coil_volts
        self.position, self.velocity, self.currents = advance_rk4(
            self.position, self.velocity, self.currents, self._volts, duration, self.p.substeps, self._geometry,
            self._kv, self._contact, self.p.mass + self.added_mass, self.p.gravity, self._inertias,
            self._stiffness, self._damping, self.torques, self._model, self._coil, self._kf)

    def kernel_constants(self):
        """The constant arguments of :func:`advance_rk4` and :func:`measure` for this body, by name
        (``geometry``, ``sensors``, ``kv``, ``contact``, ``gravity``, ``inertias``, ``stiffness``,
        ``damping``, ``model``, ``coil``, ``kf``, ``substeps``): for loops compiled around the kernels."""
        return dict(geometry=self._geometry, sensors=self._sensors, kv=self._kv, contact=self._contact,
                    gravity=self.p.gravity, inertias=self._inertias, stiffness=self._stiffness,
                    damping=self._damping, model=self._model, coil=self._coil, kf=self._kf,
                    substeps=self.p.substeps)

    def is_finite(self):
        """False once the state has overflowed (a diverged simulation)."""
        return finite_state(self.position, self.velocity)

    def physical_violation(self):
        """``''``, or what puts the state outside the physical range: a magnet gap below zero (through
        the rail) or wider than the rest gap by the whole stop-to-stop travel (through the pads)."""
        p = self.p
        high = 2.0 * p.rest_gap - p.min_gap
        gaps = rows_dot(self._geometry, self.position).tolist()
        if min(gaps) >= 0.0 and max(gaps) <= high:
            return ''
        i, gap = next((i, gap) for i, gap in enumerate(gaps) if not 0.0 <= gap <= high)
        return (f'magnet {i + 1} gap {gap * 1e3:.3f} mm is outside the physical range '
                f'[0, {high * 1e3:g}] mm (through the {"rail" if gap < 0.0 else "pads"})')

    def sample(self):
        """Measure the body now, with the coil voltages currently held.

        Accelerations are the left limit at this instant: the body is still
        under the previous command, which is what an A/D converter sampling at
        this instant sees.
        """
        p = self.p
        gaps, sensor_gaps, sensor_accelerations, magnet, at_stop = measure(
            self.position, self.velocity, self.currents, self._volts, self._geometry, self._sensors, self._kv,
            self._contact, p.mass + self.added_mass, p.gravity, self._inertias, self._stiffness, self._damping,
            self.torques, self._model, self._coil)
        return BodySample(
            position=tuple(self.position.tolist()),
            velocity=tuple(self.velocity.tolist()),
            magnet_gaps=tuple(gaps.tolist()),
            sensor_gaps=tuple(sensor_gaps.tolist()),
            sensor_accelerations=tuple(sensor_accelerations.tolist()),
            magnet_forces=tuple(magnet.tolist()),
            at_stop=tuple(at_stop.tolist()),
            coil_currents=tuple(self.currents.tolist()) if self._model != STATIC_STAGE else
            tuple(max(v, 0.0) / p.power_stage_gain for v in self.coil_volts),
        )


def compile_kernels():
    """Compile the body's and the coils' kernels into numba's cache (``./setup.sh`` calls it after each
    build, so that no run pays the ~2 s of compilation); every body shares their one signature."""
    params = BodyParameters(dof_names=('heave',), mass=1.0, inertias=(), magnet_geometry=((1.0,),),
                            sensor_geometry=((1.0,),), magnet_kv=(1.0e-4,))
    body = MagnetSuspendedBody(params, position=(5e-3,))
    body.advance(body.coil_volts, 1e-3)
    body.sample()
    body.is_finite()
    body.physical_violation()
    settled_currents(np.zeros(1), np.ones(7))
