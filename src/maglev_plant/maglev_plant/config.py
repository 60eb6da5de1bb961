"""Parameters of the plant nodes and how they build a :class:`~maglev_plant.plant.Plant`.

``plant_node`` (the EMS body; defaults: the seed-001 vehicle, da Costa 2004, sec. 2-3 and
Annex C, docs/design.md), ``ball_plant_node`` (the
levitated ball of seed 002), ``beam_plant_node`` (the pivoted beam of seed 000)
and ``plate_plant_node`` (the triangular plate of seed 003, the same body model
as the vehicle with three magnets) share the lockstep parameters.
"""

import math

from maglev_common.actuation import ACTUATIONS, NEXT_TICK
from maglev_common.coordinates import VEHICLE_DOFS, four_corner_geometry
from maglev_common.parameters import ParameterSpec as P
from maglev_common.schedule import StepSchedule
from maglev_common.validation import ConfigError

from .ball import BallParameters, LevitatedBall
from .beam import BeamParameters, PivotedBeam
from .body import BodyParameters, MagnetSuspendedBody
from .plate import lamina_inertia, point_geometry
from .coil import CoilParameters, DriverParameters
from .plant import Plant

DOFS = VEHICLE_DOFS

LOCKSTEP_PARAMETERS = [
    P('control_rate_hz', 1000.0, 'rate of the coil commands and of the published samples', 'Hz', 1.0, 1e5),
    P('duration_s', 0.0, 'simulated time after which the plant stops (0: run until shut down)', 's', 0.0, 1e6),
    P('startup_timeout_s', 60.0, 'wall time allowed for the coil command of sample 0', 's', 0.1, 3600.0),
    P('command_timeout_s', 5.0, 'wall time allowed for each later coil command before the run fails',
      's', 0.01, 3600.0),
    P('wait_for_subscribers', 0, 'matched subscribers of truth required before sample 0 is published',
      '', 0, 1000),
    P('record_window', 0, 'samples the plant may run ahead of the recorder (record_progress); 0: no '
      'recorder to wait for.  With a recorder, sample 0 is re-sent until it holds it on every topic, and '
      'the run ends once it holds the last sample', '', 0, 900),
    P('clock_period_s', 5e-3, 'simulated time between /clock messages (at most one per sample; the data '
      'carry their own stamps, /clock sets only the nodes\' ROS clocks)', 's', 0.0, 10.0),
    P('resend_period_s', 0.25, 'wall time after which an unanswered sample is sent again', 's', 0.001, 60.0),
    P('handshake_period_s', 0.05, 'the same for sample 0 (the start handshake: it is sent until every stage '
      'and the recorder hold it, so the loop closes within this of the last match of DDS discovery)',
      's', 0.001, 60.0),
    P('actuation', NEXT_TICK, 'when the coil command of sample k takes effect: next_tick (at tick k+1, held one '
      'period: the digital loop\'s one-period delay, which the designs include) or on_arrival (at t_k: a '
      'command computed in zero time)', choices=ACTUATIONS),
]

PLANT_PARAMETERS = LOCKSTEP_PARAMETERS + [
    P('dof_names', list(DOFS), 'generalised coordinates of the body, heave first'),
    P('mass', 97.6, 'body mass; 88.3 kg vehicle + 9.3 kg load (the text says 97 kg, erratum 1)', 'kg',
      0.0, 1e5),
    P('inertias', [5.9156, 7.9287, 5.9156], 'I_xx (roll), I_yy (pitch), I_t (torsion, = I_xx)', 'kg m^2',
      0.0, 1e5),
    P('stiffness', [0.0, 0.0, 0.0, 0.0], 'restoring stiffness per coordinate (torsional elasticity)',
      'N/m or N m/rad', 0.0, 1e9),
    P('damping', [0.0, 0.0, 0.0, 0.0], 'damping per coordinate', 'N s/m or N m s/rad', 0.0, 1e9),
    P('magnet_lateral', 0.1575, 'B: magnet centres to the x axis', 'm', 0.0, 10.0),
    P('magnet_longitudinal', 0.2565, 'L: magnet centres to the y axis', 'm', 0.0, 10.0),
    P('sensor_lateral', 0.2485, 'b/2: gap sensors to the x axis (b = 0.497 m)', 'm', 0.0, 10.0),
    P('sensor_longitudinal', 0.2565, 'l/2: gap sensors to the y axis (l = 0.513 m)', 'm', 0.0, 10.0),
    P('magnet_kv', [6.0e-4, 7.2e-4, 6.1e-4, 7.8e-4],
      'k_v of the plant magnets, F = k_v (v/z)^2 (Table C.4 adjusted; theoretical 7.22e-4)',
      'N m^2/V^2', 0.0, 1.0, length=4),
    P('rest_gap', 7.5e-3, 'gap with the vehicle on its pads: upper mechanical stop', 'm', 0.0, 0.1),
    P('min_gap', 0.5e-3, 'gap with a magnet on the rail: lower mechanical stop (not in the seed)', 'm',
      0.0, 0.1),
    P('contact_stiffness', 1.0e8, 'penalty stiffness of a stop, per magnet (a magnet hitting the rail at full '
      'command, ~1.4 m/s, compresses it by < 0.3 mm: it never passes the rail)', 'N/m', 0.0, 1e12),
    P('contact_damping', 1.0e5, 'penalty damping of a stop, per magnet (about critical for a corner\'s 24-37 kg)',
      'N s/m', 0.0, 1e9),
    P('gravity', 9.807, 'gravitational acceleration (seed value)', 'm/s^2', 0.0, 100.0),
    P('pole_face_area', 1.92e-3, 'area of each of a magnet\'s two pole faces, a c = 0.03 x 0.064 m (Annex C); '
      'the iron saturates above 0.8 saturation_flux_density (F = B^2 A / mu_0); 0: no saturation', 'm^2',
      0.0, 1.0),
    P('saturation_flux_density', 1.5, 'flux density at which the magnets\' iron saturates (not in the seed: '
      'a typical value for mild steel)', 'T', 0.1, 5.0),
    P('integration_step_s', 2.5e-4, 'longest RK4 step: ceil(period / step) steps per control period (4 at '
      '1 kHz, 1 at 5 kHz; the fastest mode, a stop contact, is ~2000 rad/s)', 's', 1e-7, 0.1),
    P('coil_model', 'static', 'power stage and coils: static (the seed: v = k_pot i at once) or rl (coil '
      'R-L dynamics behind a current-loop power stage, maglev_plant.coil)', choices=('static', 'rl')),
    P('power_stage_gain', 1.68, 'k_pot of eq. C.3: settled coil current = command / k_pot', 'V/A', 1e-6, 1e3),
    P('coil_resistance', 10.0, 'coil resistance (rl; not in the seed: an assumption)', 'ohm', 1e-6, 1e4),
    P('supply_volts', 55.0, 'power-stage supply, the coil voltage limit (rl; Table 1.1)', 'V', 1e-3, 1e4),
    P('current_loop_gain', 400.0, 'proportional gain of the power stage current loop (rl; an assumption)',
      'V/A', 0.0, 1e6),
    P('leakage_inductance', 0.0, 'inductance in series with 2 k_f / z (rl)', 'H', 0.0, 100.0),
    P('initial_position', [7.5e-3, 0.0, 0.0, 0.0], 'initial [z, phi, theta, xi]; z is the gap, down +',
      'm, rad', -1.0, 1.0),
    P('added_mass.times_s', [], 'instants of the added-mass steps', 's', 0.0, 1e6),
    P('added_mass.values_kg', [], 'added mass from each instant on', 'kg', -1e5, 1e5),
] + [p for dof in DOFS for p in (
    P(f'torque.{dof}.times_s', [], f'instants of the {dof} disturbance steps', 's', 0.0, 1e6),
    P(f'torque.{dof}.values', [], f'{dof} disturbance from each instant on (heave: N down +)',
      'N or N m', -1e6, 1e6))]


def build_plant(values):
    """A :class:`Plant` from validated plant_node parameter values."""
    dofs = tuple(values['dof_names'])
    if dofs != DOFS[:len(dofs)] or len(dofs) < 3:
        raise ConfigError('plant_node.dof_names', f'must be {list(DOFS[:3])} or {list(DOFS)}')
    n = len(dofs)
    for name in ('inertias', 'stiffness', 'damping', 'initial_position'):
        expected = n - 1 if name == 'inertias' else n
        if len(values[name]) != expected:
            raise ConfigError(f'plant_node.{name}', f'has {len(values[name])} elements, {expected} '
                                                    f'are required for dof_names {list(dofs)}')
    params = BodyParameters(
        dof_names=dofs, mass=values['mass'], inertias=tuple(values['inertias']),
        magnet_geometry=four_corner_geometry(values['magnet_lateral'], values['magnet_longitudinal'], dofs),
        sensor_geometry=four_corner_geometry(values['sensor_lateral'], values['sensor_longitudinal'], dofs),
        magnet_kv=tuple(values['magnet_kv']), stiffness=tuple(values['stiffness']),
        damping=tuple(values['damping']), rest_gap=values['rest_gap'], min_gap=values['min_gap'],
        contact_stiffness=values['contact_stiffness'], contact_damping=values['contact_damping'],
        gravity=values['gravity'], substeps=_substeps(values), power_stage_gain=values['power_stage_gain'],
        pole_face_area=values['pole_face_area'] or None,
        saturation_flux_density=values['saturation_flux_density'],
        coils=None if values['coil_model'] == 'static'
        else CoilParameters(magnet_kv=tuple(values['magnet_kv']), power_stage_gain=values['power_stage_gain'],
                            resistance=values['coil_resistance'], supply_volts=values['supply_volts'],
                            current_loop_gain=values['current_loop_gain'],
                            leakage_inductance=values['leakage_inductance']))
    return _body_plant(values, params, dofs)


def _body_plant(values, params, dofs):
    """The :class:`Plant` of a :class:`MagnetSuspendedBody` whose initial gaps are inside the stops."""
    body = MagnetSuspendedBody(params, position=values['initial_position'])
    for i, gap in enumerate(body.sample().magnet_gaps):
        if not params.min_gap <= gap <= params.rest_gap + 1e-9:
            raise ConfigError('plant_node.initial_position',
                              f'puts magnet {i + 1} at a gap of {gap * 1e3:.3f} mm, outside the stops '
                              f'[{params.min_gap * 1e3:g}, {params.rest_gap * 1e3:g}] mm')
    return Plant(body, values['control_rate_hz'], *_disturbances(values, params.mass, dofs),
                 actuation=values['actuation'])


def _substeps(values):
    """RK4 steps per control period: the fewest with steps of at most ``integration_step_s``."""
    return max(1, math.ceil(1.0 / (values['control_rate_hz'] * values['integration_step_s']) - 1e-9))


def _disturbances(values, body_mass, dofs):
    """``(added mass, torques)`` schedules of a plant node's parameter values (no added mass if the
    node has no such parameters: the beam)."""
    added_mass = StepSchedule('plant_node.added_mass', 0.0, values.get('added_mass.times_s', []),
                              values.get('added_mass.values_kg', []))
    for i, mass in enumerate(added_mass.values):
        if mass <= -body_mass:
            raise ConfigError(f'plant_node.added_mass.values_kg[{i}]',
                              f'{mass:g} kg would leave no mass (the body is {body_mass:g} kg)')
    torques = {dof: StepSchedule(f'plant_node.torque.{dof}', 0.0, values[f'torque.{dof}.times_s'],
                                 values[f'torque.{dof}.values'])
               for dof in dofs if values[f'torque.{dof}.times_s']}
    return added_mass, torques


BALL_PLANT_PARAMETERS = LOCKSTEP_PARAMETERS + [
    P('mass', 0.04, 'ball mass (seed 002)', 'kg', 0.0, 100.0),
    P('force_constant', 1e-4, 'k of F = k (i / x)^2 (seed 002; unit inferred)', 'N m^2/A^2', 0.0, 10.0),
    P('coil_resistance', 1.2, 'coil resistance R', 'ohm', 0.0, 1e4),
    P('coil_inductance', 0.01, 'coil inductance L (constant, as eq. 10)', 'H', 0.0, 100.0),
    P('rest_gap', 0.02, 'gap at which the ball rests on its support (not in the seed)', 'm', 0.0, 1.0),
    P('min_gap', 0.002, 'gap at which the ball touches the coil (not in the seed)', 'm', 0.0, 1.0),
    P('contact_stiffness', 2.0e4, 'penalty stiffness of a stop', 'N/m', 0.0, 1e12),
    P('contact_damping', 20.0, 'penalty damping of a stop', 'N s/m', 0.0, 1e9),
    P('gravity', 9.81, 'gravitational acceleration (seed 002 value)', 'm/s^2', 0.0, 100.0),
    P('integration_step_s', 2.5e-4, 'longest RK4 step', 's', 1e-7, 0.1),
    P('initial_position', [0.012], 'initial gap [x] (the ball starts at rest there, coil at the holding '
      'current unless it rests on its support)', 'm', 0.0, 1.0, length=1),
    P('added_mass.times_s', [], 'instants of the added-mass steps', 's', 0.0, 1e6),
    P('added_mass.values_kg', [], 'added mass from each instant on', 'kg', -100.0, 100.0),
    P('torque.heave.times_s', [], 'instants of the disturbance-force steps', 's', 0.0, 1e6),
    P('torque.heave.values', [], 'disturbance force on the ball from each instant on, N down +', 'N',
      -1e3, 1e3),
]


def build_ball_plant(values):
    """A :class:`Plant` around a :class:`~maglev_plant.ball.LevitatedBall` from ball_plant_node values."""
    rate = values['control_rate_hz']
    params = BallParameters(
        mass=values['mass'], force_constant=values['force_constant'], resistance=values['coil_resistance'],
        inductance=values['coil_inductance'], rest_gap=values['rest_gap'], min_gap=values['min_gap'],
        contact_stiffness=values['contact_stiffness'], contact_damping=values['contact_damping'],
        gravity=values['gravity'], substeps=_substeps(values))
    gap = values['initial_position'][0]
    body = LevitatedBall(params, gap, energised=gap < params.rest_gap)
    return Plant(body, rate, *_disturbances(values, params.mass, ('heave',)),
                 actuation=values['actuation'])


BEAM_PLANT_PARAMETERS = LOCKSTEP_PARAMETERS + [
    P('mass', 0.15, 'beam mass m (seed 000, Table 6)', 'kg', 0.0, 100.0),
    P('magnet_arm', 0.23, 'l: beam centre to the permanent magnet', 'm', 0.0, 10.0),
    P('cm_offset', 0.014, 'r: centre of mass to the pivot', 'm', 0.0, 10.0),
    P('inertia', 0.967, 'J about the pivot (Table 6; a 0.15 kg, 0.46 m beam would have ~2.6e-3)', 'kg m^2',
      0.0, 1e3),
    P('force_constant', 3.0e-7, 'C_e of the torque C_e (i / (l sin theta))^2 (Table 6, eq. 7.4)', '', 0.0, 1.0),
    P('coil_resistance', 1.6, 'coil resistance R', 'ohm', 0.0, 1e4),
    P('coil_inductance', 0.96e-3, 'coil inductance L', 'H', 0.0, 100.0),
    P('gravity', 9.81, 'gravitational acceleration', 'm/s^2', 0.0, 100.0),
    P('min_angle', -0.029, 'lower stop: the magnet reaches the surface (sec. 7.2)', 'rad', -1.5, 1.5),
    P('max_angle', 0.1, 'upper stop (not in the seed)', 'rad', -1.5, 1.5),
    P('singular_angle', 1e-4, '|sin theta| of the force law is floored at sin of this (singular at 0)', 'rad',
      1e-9, 0.1),
    P('integration_step_s', 1e-4, 'longest RK4 step (the electrical pole is at -R/L = -1667 rad/s)', 's',
      1e-7, 0.1),
    P('initial_position', [0.001], 'initial angle [theta] (the seed linearises at 0.001 rad)', 'rad',
      -1.5, 1.5, length=1),
    P('torque.pitch.times_s', [], 'instants of the disturbance-torque steps', 's', 0.0, 1e6),
    P('torque.pitch.values', [], 'disturbance torque about the pivot from each instant on, theta +', 'N m',
      -100.0, 100.0),
]


def build_beam_plant(values):
    """A :class:`Plant` around a :class:`~maglev_plant.beam.PivotedBeam` from beam_plant_node values."""
    params = BeamParameters(
        mass=values['mass'], magnet_arm=values['magnet_arm'], cm_offset=values['cm_offset'],
        inertia=values['inertia'], force_constant=values['force_constant'], resistance=values['coil_resistance'],
        inductance=values['coil_inductance'], gravity=values['gravity'], min_angle=values['min_angle'],
        max_angle=values['max_angle'], singular_angle=values['singular_angle'], substeps=_substeps(values))
    body = PivotedBeam(params, values['initial_position'][0])
    return Plant(body, values['control_rate_hz'], *_disturbances(values, params.mass, ('pitch',)),
                 actuation=values['actuation'])


PLATE_DOFS = VEHICLE_DOFS[:3]   # the rigid plate of seed 003

PLATE_PLANT_PARAMETERS = LOCKSTEP_PARAMETERS + [
    P('mass', 0.075, 'plate mass; not in the seed: three times the 25 g its 1-DOF model gives a point', 'kg',
      0.0, 100.0),
    P('plate_side', 0.3, 'side a of the equilateral plate; roll and pitch inertia M a^2 / 24 (thin lamina)',
      'm', 0.0, 10.0),
    P('magnet_radius', 0.15, 'centroid to each magnet ("near each vertex"; the vertices are at 0.173 m)',
      'm', 0.0, 10.0),
    P('magnet_angles_deg', [90.0, 210.0, 330.0], 'angle of each magnet from the x axis (toward y)', 'deg',
      -360.0, 360.0, length=3),
    P('sensor_radius', 0.15, 'centroid to each light barrier\'s shutter (colocated with its magnet)', 'm',
      0.0, 10.0),
    P('sensor_angles_deg', [90.0, 210.0, 330.0], 'angle of each barrier from the x axis', 'deg', -360.0,
      360.0, length=3),
    P('force_constant', 5.598e-5, 'k of F = k (i / g)^2 per magnet (eq. 5.5: 1.782 pi 1e-5)', 'N m^2/A^2',
      0.0, 1.0),
    P('driver_gain', 0.4, 'driver transconductance: 0-5 V -> 0-2.0 A (sec. 3.4)', 'A/V', 1e-6, 1e3),
    P('max_current', 2.0, 'driver current limit', 'A', 1e-6, 1e3),
    P('driver_model', 'lagged', 'lagged (first-order current loop of time constant driver_time_constant_s, '
      'limited to max_current) or ideal (the current follows the command at once, as the seed\'s design '
      'model; limited only by the command range)',
      choices=('lagged', 'ideal')),
    P('driver_time_constant_s', 2.0e-3, 'current-loop time constant (lagged; not in the seed: an assumption, '
      'the slowest that settles each step of Fig. 3.8\'s 100 Hz square wave)', 's', 1e-7, 1.0),
    P('rest_gap', 0.02, 'gap with the plate on its supports (the seed\'s nominal 2 cm): upper stop', 'm',
      0.0, 1.0),
    P('min_gap', 0.01, 'gap at which the plate would touch a magnet (not in the seed)', 'm', 0.0, 1.0),
    P('contact_stiffness', 2.0e4, 'penalty stiffness of a stop, per point', 'N/m', 0.0, 1e12),
    P('contact_damping', 20.0, 'penalty damping of a stop, per point', 'N s/m', 0.0, 1e9),
    P('gravity', 9.81, 'gravitational acceleration (seed 003 value)', 'm/s^2', 0.0, 100.0),
    P('integration_step_s', 2.5e-4, 'longest RK4 step', 's', 1e-7, 0.1),
    P('initial_position', [0.0185, 0.0, 0.0], 'initial [z, phi, theta] (seed equilibrium x0 = 18.5 mm)',
      'm, rad', -1.0, 1.0, length=3),
    P('added_mass.times_s', [], 'instants of the added-mass steps', 's', 0.0, 1e6),
    P('added_mass.values_kg', [], 'added mass from each instant on (at the centroid)', 'kg', -100.0, 100.0),
] + [p for dof in PLATE_DOFS for p in (
    P(f'torque.{dof}.times_s', [], f'instants of the {dof} disturbance steps', 's', 0.0, 1e6),
    P(f'torque.{dof}.values', [], f'{dof} disturbance from each instant on (heave: N down +)', 'N or N m',
      -1e3, 1e3))]


def build_plate_plant(values):
    """A :class:`Plant` of the seed-003 triangular plate from validated plate_plant_node values.

    The plate is a :class:`MagnetSuspendedBody` with coordinates heave, roll, pitch
    and three point magnets (:mod:`maglev_plant.plate`); ``F_i = k (i_i / g_i)^2``
    with the driver current ``i_i`` (``k_v = k driver_gain^2`` on the command volts).
    """
    k_pot = 1.0 / values['driver_gain']
    magnet_kv = (values['force_constant'] / k_pot ** 2,) * 3
    params = BodyParameters(
        dof_names=PLATE_DOFS, mass=values['mass'], inertias=lamina_inertia(values['mass'], values['plate_side']),
        magnet_geometry=point_geometry(values['magnet_radius'], values['magnet_angles_deg']),
        sensor_geometry=point_geometry(values['sensor_radius'], values['sensor_angles_deg']),
        magnet_kv=magnet_kv, rest_gap=values['rest_gap'], min_gap=values['min_gap'],
        contact_stiffness=values['contact_stiffness'], contact_damping=values['contact_damping'],
        gravity=values['gravity'], substeps=_substeps(values), power_stage_gain=k_pot,
        coils=None if values['driver_model'] == 'ideal'
        else DriverParameters(magnet_kv=magnet_kv, power_stage_gain=k_pot,
                              time_constant=values['driver_time_constant_s'], max_current=values['max_current']))
    return _body_plant(values, params, PLATE_DOFS)
