"""Parameters of rlq_node and allocation_node, and the objects they build.

Defaults: the heave RLQ design of seed 001 (sec. 5.4, with M = 97.6 kg, see
erratum 1) and the non-rigid exact-inverse allocation (sec. 3.3.3) with the
adjusted k_v of Table C.4.
"""

from maglev_common.parameters import ParameterSpec as P
from maglev_common.schedule import StepSchedule
from maglev_common.validation import ConfigError
from maglev_plant.body import four_corner_geometry

from .allocation import ExactInverseAllocation, MinMaxAllocation
from .rlq import RlqController, design_rlq, dof_input_sign

#: Seed-001 designs (sec. 5.4-5.6): dof -> (inertia, auxiliary zero, 1/rho).
SEED_RLQ_DESIGNS = {
    'heave': (97.6, -32.0, 184000.0),
    'roll': (5.9156, -32.0, 700.0),
    'pitch': (7.9287, -32.0, 1340.0),
    'torsion': (5.9156, -40.0, 1800.0),
}

RLQ_PARAMETERS = [
    P('dof', 'heave', 'controlled coordinate; the node reads it from dof_state and publishes <dof>/effort',
      choices=('heave', 'roll', 'pitch', 'torsion')),
    P('control_rate_hz', 1000.0, 'rate of the samples; the integral is discretised for it', 'Hz', 1.0, 1e5),
    P('inertia', 97.6, 'mass (heave) or moment of inertia of the DOF used in the design', 'kg or kg m^2',
      1e-9, 1e6),
    P('auxiliary_zero', -32.0, 'double auxiliary zero of the root-square-locus design', 'rad/s', -1e4, -1e-9),
    P('inverse_rho', 184000.0, '1/rho, the gain of the root-square locus', '', 1e-12, 1e15),
    P('gains', [], 'K1, K2, K3 to use instead of the design (empty: design at start-up)'),
    P('initial_effort', 0.0, 'effort at zero error on the first sample (equilibrium start)', 'N or N m',
      -1e6, 1e6),
    P('reference', 0.0, 'reference position before any scheduled step; a run-time change replaces '
      'the schedule from then on', 'm or rad', -1.0, 1.0, read_only=False),
    P('reference_steps.times_s', [], 'instants of the reference steps', 's', 0.0, 1e6),
    P('reference_steps.values', [], 'reference reached at each instant', 'm or rad', -1.0, 1.0),
    P('reference_steps.ramps_s', [], 'ramp duration to each value (empty or 0: steps)', 's', 0.0, 1e6),
]

ALLOCATION_PARAMETERS = [
    P('method', 'exact_inverse', 'exact_inverse (non-rigid, 4 DOF, eq. 3.41) or min_max (rigid, 3 DOF, '
      'sec. 3.3.2)', choices=('exact_inverse', 'min_max')),
    P('dofs', ['heave', 'roll', 'pitch', 'torsion'], 'efforts to combine, in this order'),
    P('gap_names', ['gap_1', 'gap_2', 'gap_3', 'gap_4'], 'expected names on gap_state'),
    P('magnet_lateral', 0.1575, 'B used by the allocation', 'm', 1e-6, 10.0),
    P('magnet_longitudinal', 0.2565, 'L used by the allocation', 'm', 1e-6, 10.0),
    P('magnet_kv', [6.0e-4, 7.2e-4, 6.1e-4, 7.8e-4], 'k_v assumed for each magnet (Table C.4)',
      'N m^2/V^2', 1e-9, 1.0, length=4),
    P('max_volts', 5.0, 'command limit (the seed kept |v| <= 5 V)', 'V', 0.0, 1000.0),
    P('negative_force', 'clamp', 'negative force request: clamp to 0, or abs() as the seed code did',
      choices=('clamp', 'abs')),
    P('safe_volts', [0.0, 0.0, 0.0, 0.0], 'command sent when inputs are lost (coils off: the vehicle '
      'settles on its pads)', 'V', 0.0, 1000.0, length=4),
    P('input_timeout_s', 0.5, 'wall time an incomplete sample may wait before the safe command', 's',
      0.001, 60.0),
]


def build_rlq(values):
    """``(controller, design, reference schedule)`` from validated rlq_node parameters.

    ``design`` is the :class:`~maglev_controllers.rlq.RlqDesign` computed from
    the inertia, zero and 1/rho, or ``None`` when explicit gains are given.
    """
    dof = values['dof']
    design = None
    gains = values['gains']
    if gains:
        if len(gains) != 3:
            raise ConfigError('rlq_node.gains', f'has {len(gains)} elements, 3 (K1, K2, K3) are required')
    else:
        design = design_rlq(values['inertia'], dof_input_sign(dof), values['auxiliary_zero'],
                            values['inverse_rho'])
        gains = design.gains
    controller = RlqController(gains, values['control_rate_hz'], values['initial_effort'])
    reference = StepSchedule('rlq_node.reference_steps', values['reference'],
                             values['reference_steps.times_s'], values['reference_steps.values'],
                             values['reference_steps.ramps_s'])
    return controller, design, reference


def build_allocation(values):
    """The allocation object chosen by ``method`` from validated allocation_node parameters."""
    dofs = tuple(values['dofs'])
    expected = ('heave', 'roll', 'pitch', 'torsion') if values['method'] == 'exact_inverse' \
        else ('heave', 'roll', 'pitch')
    if dofs != expected:
        raise ConfigError('allocation_node.dofs', f'{values["method"]} needs {list(expected)}, got {list(dofs)}')
    if len(values['gap_names']) != 4:
        raise ConfigError('allocation_node.gap_names', 'needs one name per magnet (4)')
    if values['method'] == 'min_max':
        return MinMaxAllocation(values['magnet_lateral'], values['magnet_longitudinal'], values['magnet_kv'],
                                values['max_volts'], values['negative_force'])
    geometry = four_corner_geometry(values['magnet_lateral'], values['magnet_longitudinal'], dofs)
    return ExactInverseAllocation(geometry, values['magnet_kv'], values['max_volts'],
                                  values['negative_force'])
