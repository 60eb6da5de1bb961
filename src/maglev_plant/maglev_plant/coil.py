"""Coil electrical dynamics behind a current-controlled power stage (optional).

Two models, both described to :class:`~maglev_plant.body.MagnetSuspendedBody`
by :meth:`kernel` (a model number and its constants) and integrated by its
compiled RK4 through :func:`current_rates`:

* :class:`CoilParameters`, the R-L coils of the seed-001 vehicle (docs/seeds/001_costa_vehicle.md sec. 5);
* :class:`DriverParameters`, the current-controlled PWM drivers of the
  seed-003 plate as a first-order current loop.

The equations are numba-compiled functions (``@njit(cache=True)``): they run
inside the body's integration on every RK4 stage.

R-L coils
---------

The seed models the power stage as the static gain ``v = k_pot i`` (eq. C.3) and
gives no coil resistance or inductance.  This module adds what a real coil
does, for studies of how much that idealisation matters:

* inductance from the magnetic circuit, ``L(z) = 2 k_f / z`` (+ leakage), with
  ``k_f = k_v k_pot^2`` per magnet (so that a settled coil gives the seed's force
  ``F = k_v (v / z)^2``; 0.816 H at 5 mm for the theoretical k_v);
* the flux equation ``d(L i)/dt = u - R i``, i.e.
  ``L di/dt = u - R i + (2 k_f i / z^2) dz/dt`` (the motional EMF);
* the power stage as a proportional current loop with resistance feed-forward,
  ``u = clip(R i_ref + K_a (i_ref - i), -U_s, U_s)``, ``i_ref = v / k_pot``: it
  settles exactly at the seed's static gain, with a small-signal current
  bandwidth ``(R + K_a) / L(z)`` and a slew limited by the supply ``U_s`` (55 V,
  Table 1.1); the current cannot reverse (``i >= 0``, freewheeling diodes).

``R`` and ``K_a`` are not in the seed: their defaults are assumptions, named
as such in the plant's parameters and docs/design.md.
"""

from dataclasses import dataclass

import numpy as np
from numba import njit

from maglev_common.validation import non_negative, positive, vector

#: Model numbers of :func:`current_rates` (0: the seed's static power stage, no coil state).
STATIC_STAGE, RL_COILS, LAGGED_DRIVERS = 0, 1, 2


@dataclass
class CoilParameters:
    """Electrical parameters of the coils and their power stage (SI units).

    Attributes
    ----------
    magnet_kv : tuple of float
        ``k_v`` per magnet, N m^2/V^2 (``k_f = k_v k_pot^2``).
    power_stage_gain : float
        ``k_pot``, V/A: the settled current is ``v / k_pot`` (eq. C.3, 1.68).
    resistance : float
        Coil resistance ``R``, ohm (not in the seed).
    supply_volts : float
        Supply ``U_s`` of the power stage, V (55 V, Table 1.1).
    current_loop_gain : float
        ``K_a``, V/A, proportional gain of the power stage's current loop.
    leakage_inductance : float
        Inductance in series with ``2 k_f / z``, H.
    """

    magnet_kv: tuple
    power_stage_gain: float = 1.68
    resistance: float = 10.0
    supply_volts: float = 55.0
    current_loop_gain: float = 400.0
    leakage_inductance: float = 0.0

    def __post_init__(self):
        self.magnet_kv = vector('plant.magnet_kv', self.magnet_kv, check=positive, unit='N m^2/V^2')
        self.power_stage_gain = positive('plant.power_stage_gain', self.power_stage_gain, 'V/A')
        self.resistance = positive('plant.coil_resistance', self.resistance, 'ohm')
        self.supply_volts = positive('plant.supply_volts', self.supply_volts, 'V')
        self.current_loop_gain = non_negative('plant.current_loop_gain', self.current_loop_gain, 'V/A')
        self.leakage_inductance = non_negative('plant.leakage_inductance', self.leakage_inductance, 'H')
        self.magnet_kf = tuple(kv * self.power_stage_gain ** 2 for kv in self.magnet_kv)

    def kernel(self):
        """``(model, constants, k_f)`` for :func:`current_rates`."""
        constants = np.array([self.power_stage_gain, np.inf, self.resistance, self.supply_volts,
                              self.current_loop_gain, self.leakage_inductance, 0.0])
        return RL_COILS, constants, np.array(self.magnet_kf)


@dataclass
class DriverParameters:
    """Current-controlled drivers of seed 003 (sec. 3.4, App. C), one per magnet (SI units).

    The seed's driver is a PWM current source (LM3524, 15 kHz) trimmed to
    0-5 V -> 0-2.0 A (``i_ref = v / k_pot`` with ``k_pot = 2.5 V/A``); unipolar
    (freewheel diode, no H-bridge).  The seed gives no bandwidth: Fig. 3.8 shows the
    current following a 100 Hz square wave, each step settled within the 5 ms
    half period.  The model is a first-order current loop
    ``tau di/dt = clip(i_ref, 0, i_max) - i``; ``tau`` is an assumption
    (config/rigs/dasilva_plate.yaml).

    Attributes
    ----------
    magnet_kv : tuple of float
        ``k_v`` per magnet, N m^2/V^2, so that ``F = k_v (k_pot i / g)^2 = k i^2 / g^2``
        with ``k = k_v k_pot^2`` (eq. 5.5: k = 5.598e-5 N m^2/A^2).
    power_stage_gain : float
        ``k_pot``, V/A: the settled current is ``v / k_pot``.
    time_constant : float
        ``tau`` of the current loop, s (for an ideal driver use the plant's static stage).
    max_current : float
        Driver current limit, A (2.0 A by design).
    """

    magnet_kv: tuple
    power_stage_gain: float = 2.5
    time_constant: float = 2.0e-3
    max_current: float = 2.0

    def __post_init__(self):
        self.magnet_kv = vector('plant.magnet_kv', self.magnet_kv, check=positive, unit='N m^2/V^2')
        self.power_stage_gain = positive('plant.power_stage_gain', self.power_stage_gain, 'V/A')
        self.time_constant = positive('plant.driver_time_constant', self.time_constant, 's')
        self.max_current = positive('plant.max_current', self.max_current, 'A')

    def kernel(self):
        """``(model, constants, k_f)`` for :func:`current_rates` (k_f unused: the loop regulates the current)."""
        constants = np.array([self.power_stage_gain, self.max_current, 0.0, 0.0, 0.0, 0.0, self.time_constant])
        return LAGGED_DRIVERS, constants, np.zeros(len(self.magnet_kv))


#: Positions in the constants array of :meth:`CoilParameters.kernel` / :meth:`DriverParameters.kernel`.
K_POT, I_MAX, RESISTANCE, SUPPLY, LOOP_GAIN, LEAKAGE, TIME_CONSTANT = range(7)


@njit(cache=True)
def settled_currents(volts, constants):
    """Currents the stage holds for ``volts`` (V) once settled: ``clip(v / k_pot, 0, i_max)``, A."""
    out = np.empty(volts.shape[0])
    for j in range(volts.shape[0]):
        out[j] = min(max(volts[j], 0.0) / constants[K_POT], constants[I_MAX])
    return out


@njit(cache=True)
def current_rates(model, constants, kf, currents, volts, gaps, gap_rates, floor):
    """``di/dt`` (A/s) of each coil for the commands ``volts`` (V), at ``gaps`` (m, below ``floor``
    taken as ``floor``) closing at ``gap_rates`` (m/s); see the module docstring.

    ``model`` is :data:`RL_COILS` (flux equation behind the clipped current loop; the current
    cannot reverse) or :data:`LAGGED_DRIVERS` (``tau di/dt = clip(v / k_pot, 0, i_max) - i``).
    """
    out = np.empty(currents.shape[0])
    k_pot = constants[K_POT]
    if model == LAGGED_DRIVERS:
        tau, top = constants[TIME_CONSTANT], constants[I_MAX]
        for j in range(currents.shape[0]):
            out[j] = (min(max(volts[j], 0.0) / k_pot, top) - currents[j]) / tau
        return out
    r, supply, gain, leakage = constants[RESISTANCE], constants[SUPPLY], constants[LOOP_GAIN], constants[LEAKAGE]
    for j in range(currents.shape[0]):
        i, z = currents[j], gaps[j] if gaps[j] > floor else floor
        reference = (volts[j] if volts[j] > 0.0 else 0.0) / k_pot
        u = r * reference + gain * (reference - i)
        u = supply if u > supply else -supply if u < -supply else u
        rate = (u - r * i + 2.0 * kf[j] * i * gap_rates[j] / (z * z)) / (2.0 * kf[j] / z + leakage)
        out[j] = 0.0 if i <= 0.0 and rate < 0.0 else rate
    return out
