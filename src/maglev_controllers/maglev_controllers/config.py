"""Parameters of rlq_node, hinf_node and allocation_node, and the objects they build.

Defaults: the heave designs of seed 001 (RLQ of sec. 5.4 with M = 97.6 kg, see
erratum 1; H2/Hinf of sec. 5.7 with the maximum-phase-margin K_c) and the
non-rigid exact-inverse allocation (sec. 3.3.3) with the adjusted k_v of
Table C.4.

A controller node controls one coordinate, ``dof``: heave, roll, pitch or
torsion, read from ``dof_state``, or a corner gap ``gap_1``..``gap_4`` (the
SISO set of sec. 3.3.4), read from ``gap_state``.

Each builder imports its control law when called: the laws' designs need
python-control and scipy (about 1.2 s to import), which the allocation node's
process has no use for.  A type's ``hand_over`` gives the node the design made by the
runner (``maglev run``, which imports python-control anyway) as parameters, so that the
node's process does not import it: rlq_node's ``design: handed_over``.

A controller set's ``type`` is a name registered in the entry-point group
``maglev.controller_types`` (:func:`controller_types`): the built-in types below
(``RLQ_TYPE`` ...) in this package's ``setup.py``, others in their own packages'
(``docs/extending.md``).
"""

import functools
from typing import Callable, NamedTuple

import numpy as np

from maglev_common import plugins
from maglev_common.actuation import ACTUATIONS, NEXT_TICK, ON_ARRIVAL
from maglev_common.coordinates import CORNER_GAPS, VEHICLE_DOFS, four_corner_geometry
from maglev_common.parameters import ParameterSpec as P
from maglev_common.schedule import StepSchedule
from maglev_common.topics import DOF_STATE, GAP_STATE
from maglev_common.validation import ConfigError

from .allocation import DirectVoltage, ExactInverseAllocation, MinMaxAllocation, PassThroughAllocation

CONTROLLED_CHOICES = VEHICLE_DOFS + CORNER_GAPS


class BuiltController(NamedTuple):
    """What a controller type's builder returns."""

    law: object          # law.step(reference, position, rate) -> effort
    design: object       # the computed design (gains, poles) the node logs; None for explicit gains
    reference: object    # the reference StepSchedule


class ControllerType(NamedTuple):
    """A controller ``type`` of a controller set: its node and how its law is built.

    Registered by name in the entry-point group ``maglev.controller_types``
    (:func:`controller_types`); ``package`` is the package whose console script ``executable``
    is: ``None`` is the top-level package of ``plugin``.
    """

    executable: str      # console script of the node (in package)
    plugin: str          # 'module:Class' of the node
    parameters: list     # ParameterSpec of the node
    build: Callable      # build(validated values) -> BuiltController
    next_tick: bool      # designs for actuation: next_tick (the one-period delay); else on_arrival only
    hand_over: Callable = None   # hand_over(validated values) -> values with the runner's design; None: none
    package: str = None  # the package of executable; None: plugin's top-level package


def state_topic(dof):
    """Topic a controller of ``dof`` reads: ``gap_state`` for a corner gap, else ``dof_state``."""
    return GAP_STATE if dof in CORNER_GAPS else DOF_STATE


def loop_parameters(inertia_description, actuation=ON_ARRIVAL):
    """Parameters every per-DOF controller node has (the coordinate, rate, timing, start and reference);
    ``actuation`` is the default of the node's ``actuation``.  The scenario compiler sets them for each
    controller it adds (``initial_effort`` only if the type has it); a controller type of another
    package starts its :class:`ParameterSpec` list with them."""
    return [
        P('actuation', actuation, 'when the plant applies the command of sample k: next_tick (at tick k+1: the '
          'design includes the one-period delay) or on_arrival (at once: the continuous design)',
          choices=ACTUATIONS),
        P('dof', 'heave', 'controlled coordinate: heave, roll, pitch, torsion (from dof_state) or a corner '
          'gap gap_1..gap_4 (from gap_state); the node publishes <dof>/effort', choices=CONTROLLED_CHOICES),
        P('control_rate_hz', 1000.0, 'rate of the samples; the design is discretised for it', 'Hz', 1.0, 1e5),
        P('inertia', 97.6, inertia_description, 'kg or kg m^2', 1e-9, 1e6),
        P('initial_effort', 0.0, 'effort at zero error on the first sample (equilibrium start)', 'N or N m',
          -1e6, 1e6),
        P('reference', 0.0, 'reference position before any scheduled step; a run-time change replaces '
          'the schedule from then on', 'm or rad', -1.0, 1.0, read_only=False),
        P('reference_steps.times_s', [], 'instants of the reference steps', 's', 0.0, 1e6),
        P('reference_steps.values', [], 'reference reached at each instant', 'm or rad', -1.0, 1.0),
        P('reference_steps.ramps_s', [], 'ramp duration to each value (empty or 0: steps)', 's', 0.0, 1e6),
    ]

RLQ_PARAMETERS = loop_parameters('mass (heave; M/4 for a corner) or moment of inertia of the DOF '
                                  'used in the design', NEXT_TICK) + [
    P('auxiliary_zero', -32.0, 'double auxiliary zero of the root-square-locus design', 'rad/s', -1e4, -1e-9),
    P('inverse_rho', 184000.0, '1/rho, the gain of the root-square locus', '', 1e-12, 1e15),
    P('design', 'lqr', 'lqr: the gains from python-control\'s lqr on the DOF model with inertia, auxiliary_zero '
      'and inverse_rho (sec. 5.4; actuation next_tick: dlqr on the delay-augmented discrete model); explicit: '
      'the gains as given; handed_over: the gains of that lqr design made by the runner (maglev run) and given '
      'in gains, for the values in gains_designed_for (other values of the node\'s own are refused: '
      'design: lqr designs for them)',
      choices=('lqr', 'explicit', 'handed_over')),
    P('gains', [], 'K1, K2, K3 (design: explicit or handed_over, on_arrival) or K1..K4 (next_tick: K4 on the '
      'previous effort)'),
    P('gains_designed_for', [], 'design: handed_over: the inertia, auxiliary_zero, inverse_rho and '
      'control_rate_hz the gains were designed for (the node refuses them if its own differ)'),
]

HINF_PARAMETERS = loop_parameters('mass or moment of inertia of the DOF: the plant 1/(I s^2) for which '
                                   'K_c is chosen') + [
    P('gain_rule', 'max_phase_margin', 'max_phase_margin: K_c of maximum phase margin on the plant 1/(I s^2) '
      '(the seed does not print K_c); explicit: gain as given', choices=('max_phase_margin', 'explicit')),
    P('gain', 0.0, 'K_c of G_c(s) (5.48) (gain_rule: explicit only)', '', 0.0, 1e15),
]

#: Efforts each allocation method combines, in order.
ALLOCATION_DOFS = {'exact_inverse': VEHICLE_DOFS, 'min_max': VEHICLE_DOFS[:3], 'pass_through': CORNER_GAPS}

ALLOCATION_PARAMETERS = [
    P('method', 'exact_inverse', 'exact_inverse (non-rigid vehicle, 4 DOF, eq. 3.41; or any square '
      'magnet_geometry, e.g. the seed-003 plate), min_max (rigid, 3 DOF, sec. 3.3.2), pass_through (SISO '
      'corners, sec. 3.3.4) or direct (each effort is a coil voltage)', choices=tuple(ALLOCATION_DOFS) + ('direct',)),
    P('dofs', list(VEHICLE_DOFS), 'efforts to combine, in this order'),
    P('gap_names', list(CORNER_GAPS), 'expected names on gap_state, one per coil'),
    P('magnet_lateral', 0.1575, 'B used by the allocation', 'm', 1e-6, 10.0),
    P('magnet_longitudinal', 0.2565, 'L used by the allocation', 'm', 1e-6, 10.0),
    P('geometry', 'four_corner', 'exact_inverse: four_corner (the vehicle\'s corners from magnet_lateral and '
      'magnet_longitudinal) or explicit (magnet_geometry)', choices=('four_corner', 'explicit')),
    P('magnet_geometry', [], 'exact_inverse with geometry: explicit: G row by row (coils x dofs), gap_i = G_i q',
      '', -100.0, 100.0),
    P('magnet_kv', [6.0e-4, 7.2e-4, 6.1e-4, 7.8e-4], 'k_v assumed for each magnet (Table C.4), one per coil',
      'N m^2/V^2', 1e-12, 1.0),
    P('max_volts', 5.0, 'command limit (the seed kept |v| <= 5 V)', 'V', 0.0, 1000.0),
    P('negative_force', 'clamp', 'negative force request: clamp to 0, or abs() as the seed code did',
      choices=('clamp', 'abs')),
    P('safe_volts', [0.0, 0.0, 0.0, 0.0], 'command sent when inputs are lost, one per coil (coils off: '
      'the vehicle settles on its pads)', 'V', 0.0, 1000.0),
    P('input_timeout_s', 0.5, 'wall time an incomplete sample may wait before the safe command', 's',
      0.001, 60.0),
]


def reference_schedule(values, node):
    """The reference :class:`~maglev_common.schedule.StepSchedule` of a controller node from its validated
    :func:`loop_parameters` values (``node`` names the fields in errors)."""
    return StepSchedule(f'{node}.reference_steps', values['reference'], values['reference_steps.times_s'],
                        values['reference_steps.values'], values['reference_steps.ramps_s'])


def refuse_next_tick(values, node, design):
    """A :class:`ConfigError` if ``values`` ask for ``actuation: next_tick`` of a controller type whose
    ``design`` cannot include the one-period delay."""
    if values['actuation'] == NEXT_TICK:
        raise ConfigError(f'{node}.actuation', f'next_tick: the {design} cannot be designed for the one-period '
                                               'delay of next_tick actuation; use actuation: on_arrival')


def _design(node):
    """Decorator of a controller builder: a design that fails in floating point for the values given
    (a degenerate model: a gap or mass near zero, a rate that loses the model to rounding) is a
    ConfigError naming the node, not an exception from inside numpy or python-control."""
    def decorate(build):
        @functools.wraps(build)
        def checked(values):
            try:
                return build(values)
            except ConfigError:
                raise
            except (ArithmeticError, ValueError, np.linalg.LinAlgError) as error:
                raise ConfigError(node, f'no design for these values ({type(error).__name__}: {error}); '
                                        'check the design model\'s parameters') from None
        return checked
    return decorate


@_design('rlq_node')
def build_rlq(values):
    """The :class:`BuiltController` (law, design, reference schedule) from validated rlq_node parameters.

    ``design`` is the :class:`~maglev_controllers.rlq.RlqDesign` computed from
    the inertia, zero and 1/rho (``design: lqr``), the one handed over with its poles
    computed here (``design: handed_over``), or ``None`` when explicit gains are given.

    ``handed_over`` is a design of its own rather than ``explicit`` gains: the gains are the
    node's lqr design, made by the runner from the node's own parameters (:func:`hand_over_rlq`),
    and the node logs them as that design, saying who made it; explicit gains are a user's,
    logged as no design.  Both are checked alike (length, finite, the loop with the delay
    stable) with numpy only, so neither imports python-control (with ``actuation: on_arrival``
    the law's Tustin integral still does).
    """
    from .rlq import (RlqController, RlqDesign, delayed_loop_poles, design_rlq, design_rlq_next_tick, dof_input_sign,
                      loop_poles)
    design = None
    gains = values['gains']
    next_tick = values['actuation'] == NEXT_TICK
    sign, rate = dof_input_sign(values['dof']), values['control_rate_hz']
    designed_for = list(values['gains_designed_for'])
    if values['design'] == 'handed_over' and designed_for != _design_inputs(values):
        raise ConfigError('rlq_node.gains_designed_for', f'the handed-over gains were designed for [inertia, '
                                                         f'auxiliary_zero, inverse_rho, control_rate_hz] = '
                                                         f'{designed_for}, this node has {_design_inputs(values)}; '
                                                         'design: lqr designs for its own values')
    if designed_for and values['design'] != 'handed_over':
        raise ConfigError('rlq_node.gains_designed_for', 'is only used with design: handed_over')
    if values['design'] in ('explicit', 'handed_over'):
        needed = 4 if next_tick else 3
        if len(gains) != needed:
            raise ConfigError('rlq_node.gains', f'has {len(gains)} elements; design: {values["design"]} with '
                                                f'actuation: {values["actuation"]} needs {needed} (K1..K{needed})')
    else:
        if gains:
            raise ConfigError('rlq_node.gains', 'are only used with design: explicit or handed_over '
                                                '(design: lqr computes them)')
        if next_tick:
            design = design_rlq_next_tick(values['inertia'], sign, values['auxiliary_zero'], values['inverse_rho'],
                                          1.0 / rate)
        else:
            design = design_rlq(values['inertia'], sign, values['auxiliary_zero'], values['inverse_rho'])
        gains = design.gains
    if next_tick:
        poles = delayed_loop_poles(gains, values['inertia'], sign, 1.0 / rate)
        if max(abs(p) for p in poles) >= 1.0:
            listed = ', '.join(f'{p.real:.4f}{p.imag:+.4f}j' for p in poles)
            raise ConfigError('rlq_node.actuation', f'next_tick at {rate:g} Hz: the {values["dof"]} loop with '
                                                    f'the one-period delay is unstable (z-plane poles {listed}; '
                                                    'one is on or outside the unit circle)')
    if values['design'] == 'handed_over':
        design = RlqDesign(gains=tuple(gains), rho=1.0 / values['inverse_rho'], handed_over=True,
                           closed_loop_poles=poles if next_tick else loop_poles(gains, values['inertia'], sign),
                           period_s=1.0 / rate if next_tick else None)
    controller = RlqController(gains, rate, values['initial_effort'])
    return BuiltController(controller, design, reference_schedule(values, 'rlq_node'))


def hand_over_rlq(values):
    """``values`` (validated rlq_node parameters) with ``design: lqr`` replaced by the same design made
    here (``design: handed_over`` and its ``gains``): what the runner gives the node, whose process then
    imports no python-control.  Other designs are returned as they are.
    """
    if values['design'] != 'lqr':
        return values
    return {**values, 'design': 'handed_over', 'gains': list(build_rlq(values).design.gains),
            'gains_designed_for': _design_inputs(values)}


def _design_inputs(values):
    """What an rlq_node's lqr design depends on beyond its actuation: ``[inertia, auxiliary_zero,
    inverse_rho, control_rate_hz]``."""
    return [float(values[name]) for name in ('inertia', 'auxiliary_zero', 'inverse_rho', 'control_rate_hz')]


@_design('hinf_node')
def build_hinf(values):
    """The :class:`BuiltController` (law, gain choice, reference schedule) from validated hinf_node parameters.

    The gain choice is the :class:`~maglev_controllers.hinf.GainChoice` of the
    maximum-phase-margin rule, or ``None`` with ``gain_rule: explicit``.
    """
    from .hinf import HinfController, max_phase_margin_gain
    from .rlq import dof_input_sign
    refuse_next_tick(values, 'hinf_node', 'H2/Hinf controller (5.48, a continuous design discretised by Tustin)')
    choice = None
    gain = values['gain']
    if values['gain_rule'] == 'explicit':
        if not gain > 0.0:
            raise ConfigError('hinf_node.gain', f'{gain!r} must be > 0 with gain_rule: explicit')
    else:
        if gain:
            raise ConfigError('hinf_node.gain', 'is only used with gain_rule: explicit '
                                                '(max_phase_margin computes it)')
        choice = max_phase_margin_gain(values['inertia'])
        gain = choice.gain
    controller = HinfController(gain, dof_input_sign(values['dof']), values['control_rate_hz'],
                                values['initial_effort'])
    return BuiltController(controller, choice, reference_schedule(values, 'hinf_node'))


STATE_FEEDBACK_PARAMETERS = [p for p in loop_parameters('', NEXT_TICK) if p.name not in ('inertia', 'initial_effort')] + [
    P('mass', 0.04, 'ball mass of the design model (seed 002)', 'kg', 0.0, 100.0),
    P('force_constant', 1e-4, 'k of F = k (i / x)^2 of the design model', 'N m^2/A^2', 0.0, 10.0),
    P('coil_resistance', 1.2, 'R of the design model', 'ohm', 0.0, 1e4),
    P('coil_inductance', 0.01, 'L of the design model', 'H', 0.0, 100.0),
    P('gravity', 9.81, 'g of the design model', 'm/s^2', 0.0, 100.0),
    P('equilibrium_gap', 0.012, 'x0, the linearisation point (seed 002: 12 mm)', 'm', 0.0, 1.0),
    P('linearisation', 'exact', 'exact (a21 = 2 g / x0, the derivative of eq. 10) or printed (a21 = g / x0, '
      "eq. 14 as printed: the seed's erratum, which its published gains use)", choices=('exact', 'printed')),
    P('controller_poles_real', [0.9199, 0.9199, 0.0, 0.0], 'z-plane poles of the tracking loop at the node '
      'rate, real parts (seed 002: 0.9199 +- 0.0774j, 0, 0; actuation next_tick adds one at 0 for the '
      'one-period delay)', '', -1.0, 1.0),
    P('controller_poles_imag', [0.0774, -0.0774, 0.0, 0.0], 'imaginary parts', '', -1.0, 1.0),
    P('observer_poles_real', [0.46, 0.46, 0.0], 'z-plane observer poles, real parts (seed: 0.46 +- 0.0387j, 0)',
      '', -1.0, 1.0),
    P('observer_poles_imag', [0.0387, -0.0387, 0.0], 'imaginary parts', '', -1.0, 1.0),
    P('min_volts', 0.0, 'lowest coil voltage the driver applies', 'V', -1000.0, 1000.0),
    P('max_volts', 12.0, 'highest coil voltage the driver applies', 'V', -1000.0, 1000.0),
]


@_design('state_feedback_node')
def build_state_feedback(values):
    """The :class:`BuiltController` (law, design, reference schedule) from validated state_feedback_node parameters."""
    from .state_feedback import (ObserverStateFeedback, ball_linear_model, conjugate_poles, design_state_feedback,
                                 design_state_feedback_next_tick)
    a, b, c, i0 = ball_linear_model(values['mass'], values['force_constant'], values['coil_resistance'],
                                    values['coil_inductance'], values['equilibrium_gap'], values['gravity'],
                                    values['linearisation'])
    design_for = design_state_feedback_next_tick if values['actuation'] == NEXT_TICK else design_state_feedback
    try:
        design = design_for(
            a, b, c, 1.0 / values['control_rate_hz'],
            conjugate_poles(values['controller_poles_real'], values['controller_poles_imag'],
                            'state_feedback_node.controller_poles'),
            conjugate_poles(values['observer_poles_real'], values['observer_poles_imag'],
                            'state_feedback_node.observer_poles'))
    except ConfigError as error:
        if error.field != 'controller.period_s':
            raise
        raise ConfigError('state_feedback_node.control_rate_hz', error.message) from None
    controller = ObserverStateFeedback(design, values['equilibrium_gap'], values['coil_resistance'] * i0,
                                       values['min_volts'], values['max_volts'])
    return BuiltController(controller, design, reference_schedule(values, 'state_feedback_node'))


def build_allocation(values):
    """The allocation object chosen by ``method`` from validated allocation_node parameters."""
    method, dofs, coils = values['method'], tuple(values['dofs']), len(values['gap_names'])
    if len(values['safe_volts']) != coils:
        raise ConfigError('allocation_node.safe_volts', f'needs one entry per coil ({coils}: gap_names)')
    if method == 'direct':
        return DirectVoltage(values['max_volts'], dofs, values['gap_names'])
    if len(values['magnet_kv']) != coils:
        raise ConfigError('allocation_node.magnet_kv', f'needs one entry per coil ({coils}: gap_names)')
    flat = values['magnet_geometry']
    if values['geometry'] == 'explicit':
        if method != 'exact_inverse':
            raise ConfigError('allocation_node.geometry', f'explicit is for method exact_inverse, not {method}')
        if len(flat) != coils * len(dofs) or coils != len(dofs):
            raise ConfigError('allocation_node.magnet_geometry', f'has {len(flat)} values; the exact inverse of '
                                                                 f'{len(dofs)} efforts needs {len(dofs)} coils '
                                                                 f'x {len(dofs)} = {len(dofs) ** 2}')
        geometry = [flat[i * coils:(i + 1) * coils] for i in range(coils)]
        return ExactInverseAllocation(geometry, values['magnet_kv'], values['max_volts'], values['negative_force'])
    if flat:
        raise ConfigError('allocation_node.magnet_geometry', 'is only used with geometry: explicit')
    expected = ALLOCATION_DOFS[method]
    if dofs != expected or coils != 4:
        raise ConfigError('allocation_node.dofs', f'{method} needs {list(expected)} on the four-corner vehicle, '
                                                  f'got {list(dofs)} and {coils} coils')
    if method == 'pass_through':
        return PassThroughAllocation(values['magnet_kv'], values['max_volts'], values['negative_force'])
    if method == 'min_max':
        return MinMaxAllocation(values['magnet_lateral'], values['magnet_longitudinal'], values['magnet_kv'],
                                values['max_volts'], values['negative_force'])
    geometry = four_corner_geometry(values['magnet_lateral'], values['magnet_longitudinal'], dofs)
    return ExactInverseAllocation(geometry, values['magnet_kv'], values['max_volts'],
                                  values['negative_force'])


PID_PARAMETERS = [p for p in loop_parameters('') if p.name not in ('inertia', 'initial_effort')] + [
    P('kp', 37.15, 'proportional gain on the error in sensor volts (seed 000 tuning 3)', 'V/V', -1e6, 1e6),
    P('ki', 87.09, 'integral gain', 'V/(V s)', 0.0, 1e6),
    P('kd', 3.82, 'derivative gain (on the measurement)', 'V s/V', 0.0, 1e6),
    P('sensor_gain', 23.57, 'H: sensor volts per unit of position, the seed feedback gain (eq. 7.1)', 'V/rad',
      -1e6, 1e6),
    P('derivative_cutoff_rad_s', 1000.0, 'w_d of the derivative filter K_d s / (1 + s / w_d)', 'rad/s',
      1e-3, 1e7),
    P('min_volts', 0.0, 'lowest coil voltage the driver applies (unipolar)', 'V', -1000.0, 1000.0),
    P('max_volts', 12.0, 'highest coil voltage the driver applies', 'V', -1000.0, 1000.0),
    P('mass', 0.15, 'beam mass of the design model', 'kg', 0.0, 100.0),
    P('magnet_arm', 0.23, 'l of the design model', 'm', 0.0, 10.0),
    P('cm_offset', 0.014, 'r of the design model', 'm', 0.0, 10.0),
    P('beam_inertia', 0.967, 'J of the design model', 'kg m^2', 0.0, 1e3),
    P('force_constant', 3.0e-7, 'C_e of the design model', '', 0.0, 1.0),
    P('coil_resistance', 1.6, 'R of the design model (the bias is R i0)', 'ohm', 0.0, 1e4),
    P('coil_inductance', 0.96e-3, 'L of the design model', 'H', 0.0, 100.0),
    P('gravity', 9.81, 'g of the design model', 'm/s^2', 0.0, 100.0),
    P('equilibrium_angle', 0.001, 'linearisation point and bias angle (seed 000: 0.001 rad)', 'rad', -1.5, 1.5),
]


@_design('pid_node')
def build_pid(values):
    """The :class:`BuiltController` (law, closed-loop design, reference schedule) from validated pid_node parameters.

    The design is python-control's ``feedback(G_c G_p, H)`` of the linear beam model,
    whose poles the node logs (seed 000 Table 8).
    """
    from maglev_plant.beam import BeamParameters

    from .pid import PidController, beam_linear_model, beam_transfer_function, closed_loop
    refuse_next_tick(values, 'pid_node', 'PID (the seed\'s Table 7 tunings of a continuous loop)')
    args = [values[k] for k in ('mass', 'magnet_arm', 'cm_offset', 'beam_inertia', 'force_constant',
                                'coil_resistance', 'coil_inductance', 'gravity', 'equilibrium_angle')]
    a, b, _ = beam_linear_model(*args)
    design = closed_loop(beam_transfer_function(a, b), values['kp'], values['ki'], values['kd'],
                         values['sensor_gain'])
    beam = BeamParameters(mass=args[0], magnet_arm=args[1], cm_offset=args[2], inertia=args[3],
                          force_constant=args[4], resistance=args[5], inductance=args[6], gravity=args[7])
    bias = values['coil_resistance'] * beam.equilibrium_current(values['equilibrium_angle'])
    controller = PidController(kp=values['kp'], ki=values['ki'], kd=values['kd'], sensor_gain=values['sensor_gain'],
                               sample_rate_hz=values['control_rate_hz'],
                               derivative_cutoff_rad_s=values['derivative_cutoff_rad_s'], bias=bias,
                               min_output=values['min_volts'], max_output=values['max_volts'])
    return BuiltController(controller, design, reference_schedule(values, 'pid_node'))


LEAD_PARAMETERS = loop_parameters('mass or moment of inertia of the coordinate (design: modal)') + [
    P('design', 'explicit', 'explicit (gain, zero_rad_s, pole_rad_s as given: the seed-003 point loops) or '
      'modal (designed on inertia, a pure inertia behind the exact-inverse allocation, for the closed-loop '
      'poles of the seed\'s 1-DOF loop at seed_point_gain)', choices=('explicit', 'modal')),
    P('gain', -370.0, 'K of K (s + zero)/(s + pole): effort per unit error at high frequency (explicit)',
      'effort/m or effort/rad', -1e9, 1e9),
    P('zero_rad_s', 49.0, 'lead zero (explicit; seed eq. 6.3: 49)', 'rad/s', 1e-6, 1e6),
    P('pole_rad_s', 149.0, 'lead pole (explicit; seed eq. 6.3: 149)', 'rad/s', 1e-6, 1e6),
    P('seed_point_gain', -370.0, 'K whose closed-loop poles on the seed\'s 1-DOF model (eq. 6.5) the modal '
      'design places (-370: the ~250 ms design of sec. 6.3)', 'A/m', -1e6, -1e-9),
    P('min_effort', -1e6, 'lowest effort (the driver command range)', 'effort', -1e9, 1e9),
    P('max_effort', 1e6, 'highest effort', 'effort', -1e9, 1e9),
]


@_design('lead_node')
def build_lead(values):
    """The :class:`BuiltController` (law, design, reference schedule) from validated lead_node parameters.

    ``design`` is the :class:`~maglev_controllers.lead.LeadDesign` of the modal
    design, or ``None`` for an explicit lead.
    """
    from .lead import LeadCompensator, design_modal_lead, point_loop_poles
    from .rlq import dof_input_sign
    refuse_next_tick(values, 'lead_node', 'lead compensator (a continuous design discretised by Tustin)')
    design = None
    gain, zero, pole = values['gain'], values['zero_rad_s'], values['pole_rad_s']
    if values['design'] == 'modal':
        design = design_modal_lead(values['inertia'], point_loop_poles(values['seed_point_gain']),
                                   dof_input_sign(values['dof']))
        gain, zero, pole = design.gain, design.zero, design.pole
    controller = LeadCompensator(gain=gain, zero=zero, pole=pole, sample_rate_hz=values['control_rate_hz'],
                                 bias=values['initial_effort'], min_effort=values['min_effort'],
                                 max_effort=values['max_effort'])
    return BuiltController(controller, design, reference_schedule(values, 'lead_node'))


# The built-in controller types, registered in maglev_controllers' setup.py (entry points
# maglev.controller_types): a controller set's ``type`` finds them as it finds any other.
RLQ_TYPE = ControllerType(executable='rlq_node', plugin='maglev_controllers.rlq_node:RlqNode',
                          parameters=RLQ_PARAMETERS, build=build_rlq, next_tick=True, hand_over=hand_over_rlq)
HINF_TYPE = ControllerType(executable='hinf_node', plugin='maglev_controllers.hinf_node:HinfNode',
                           parameters=HINF_PARAMETERS, build=build_hinf, next_tick=False)
STATE_FEEDBACK_TYPE = ControllerType(executable='state_feedback_node',
                                     plugin='maglev_controllers.state_feedback_node:StateFeedbackNode',
                                     parameters=STATE_FEEDBACK_PARAMETERS, build=build_state_feedback, next_tick=True)
PID_TYPE = ControllerType(executable='pid_node', plugin='maglev_controllers.pid_node:PidNode',
                          parameters=PID_PARAMETERS, build=build_pid, next_tick=False)
LEAD_TYPE = ControllerType(executable='lead_node', plugin='maglev_controllers.lead_node:LeadNode',
                           parameters=LEAD_PARAMETERS, build=build_lead, next_tick=False)


@functools.cache
def controller_types():
    """Controller ``type`` name -> :class:`ControllerType`: every entry of the entry-point group
    ``maglev.controller_types`` of the installed distributions, loaded once (the built-in types are
    this package's; :mod:`maglev_common.plugins`).  An entry that cannot be loaded or is not a
    :class:`ControllerType` is a :class:`ConfigError` naming it and its distribution."""
    loaded = {}
    for name, entry in plugins.entries(plugins.CONTROLLER_TYPES_GROUP).items():
        controller_type = plugins.load(entry, ControllerType)
        if controller_type.package is None:
            controller_type = controller_type._replace(package=controller_type.plugin.split('.')[0].split(':')[0])
        loaded[name] = controller_type
    return loaded


def controller_type(name, field_name='type'):
    """The registered :class:`ControllerType` called ``name``; an unknown name is a :class:`ConfigError`
    of ``field_name`` listing the registered types."""
    types = controller_types()
    if not isinstance(name, str) or name not in types:
        raise plugins.unknown(field_name, name, plugins.CONTROLLER_TYPES_GROUP, types, 'controller type')
    return types[name]


def controller_type_of(plugin):
    """The registered :class:`ControllerType` whose node is ``plugin`` ('module:Class')."""
    for candidate in controller_types().values():
        if candidate.plugin == plugin:
            return candidate
    raise ValueError(f'no registered controller type has the node {plugin!r}; the types are '
                     f'{sorted(controller_types())}')


def build_controller(plugin, values):
    """The :class:`BuiltController` of the controller node ``plugin`` ('module:Class', as in its
    :class:`ControllerType`) from its validated parameter ``values``."""
    return controller_type_of(plugin).build(values)
