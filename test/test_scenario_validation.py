"""Bad scenario input is rejected before anything starts, naming the field."""

import pytest

from maglev_bringup.compile.scenario import compile_scenario
from maglev_common.validation import ConfigError


def _error(path):
    with pytest.raises(ConfigError) as info:
        compile_scenario(path)
    return str(info.value)


def test_shipped_scenarios_compile():
    for name in ('costa_heave_step', 'costa_sensor_offset'):
        plan = compile_scenario(f'config/scenarios/{name}.yaml')
        assert [n.name for n in plan.nodes][:4] == ['plant_node', 'gap_sensor_node', 'accelerometer_node',
                                                   'measurement_node']


def test_unknown_key(scenario_file):
    assert _error(scenario_file('costa_heave_step', duraton_s=3.0)).startswith('duraton_s: unknown key')


def test_negative_duration(scenario_file):
    assert 'duration_s: -1 is outside the allowed range (0, inf] s' in _error(
        scenario_file('costa_heave_step', duration_s=-1.0))


def test_non_finite_value(scenario_file):
    message = _error(scenario_file('costa_heave_step', disturbances={'added_mass': [{'time_s': 3.0,
                                                                                   'value_kg': float('nan')}]}))
    assert message.startswith('disturbances.added_mass[0].value_kg: nan is not finite')


def test_initial_gap_outside_the_stops(scenario_file):
    message = _error(scenario_file('costa_heave_step', initial={'heave': 12e-3}))
    assert message.startswith('plant_node.initial_position: puts magnet 1 at a gap of 12.000 mm')


def test_reference_outside_the_stops(scenario_file):
    message = _error(scenario_file('costa_heave_step', references={'heave': [{'time_s': 2.0, 'value': 9e-3}]}))
    assert message.startswith('references.heave[0].value: 0.009 is outside the allowed range')


def test_unordered_steps(scenario_file):
    steps = [{'time_s': 3.0, 'value_kg': 1.0}, {'time_s': 2.0, 'value_kg': 2.0}]
    assert _error(scenario_file('costa_heave_step', disturbances={'added_mass': steps})).startswith(
        'disturbances.added_mass[1].time_s: steps must be in strictly increasing time order')


def test_unknown_sensor_channel(scenario_file):
    offsets = {'gap_offset': {'gap_5': [{'time_s': 2.0, 'value_m': 1e-3}]}}
    assert _error(scenario_file('costa_sensor_offset', disturbances=offsets)).startswith(
        'disturbances.gap_offset.gap_5: unknown key')


def test_negative_mass_and_wrong_lengths_in_the_rig(private_config):
    rig = private_config / 'rigs' / 'costa_vehicle.yaml'
    text = rig.read_text()
    rig.write_text(text.replace('mass: 97.6', 'mass: -3.0'))
    assert 'plant_node.mass: -3 is outside the allowed range [0, 100000] kg' in _error(
        'config/scenarios/costa_heave_step.yaml')
    rig.write_text(text.replace('magnet_kv: [6.0e-4, 7.2e-4, 6.1e-4, 7.8e-4]', 'magnet_kv: [6.0e-4, 7.2e-4]'))
    assert _error('config/scenarios/costa_heave_step.yaml') == \
        'plant_node.magnet_kv: has 2 elements, 4 are required'


def test_missing_file_is_named():
    assert _error('config/scenarios/nope.yaml').startswith('scenario: cannot read')


def test_a_null_or_scalar_section_is_named(private_config):
    controllers = private_config / 'controllers' / 'costa_rlq_nonrigid.yaml'
    text = controllers.read_text()
    controllers.write_text(text.replace('  roll:    {type: rlq, inertia: 5.9156, auxiliary_zero: -32.0, inverse_rho: 700.0}',
                                        '  roll: fast'))
    assert _error('config/scenarios/costa_heave_step.yaml') == \
        'controllers.controllers.roll: must be a mapping, got str'


def test_overlapping_ramps_are_named_in_the_scenario(scenario_file):
    steps = [{'time_s': 2.0, 'value': 5e-3, 'ramp_s': 1.0}, {'time_s': 2.5, 'value': 6e-3}]
    assert _error(scenario_file('costa_heave_step', references={'heave': steps})).startswith(
        'references.heave[0].ramp_s: the ramp must end before the next step starts')


def test_an_added_mass_that_removes_the_body_is_refused(scenario_file):
    message = _error(scenario_file('costa_heave_step', disturbances={'added_mass': [{'time_s': 3.0,
                                                                                   'value_kg': -100.0}]}))
    assert message.startswith('plant_node.added_mass.values_kg[0]: -100 kg would leave no mass')


def test_a_rig_extends_another_and_replaces_only_what_it_names(private_config):
    plan = compile_scenario('config/scenarios/costa_roll_step.yaml')
    plant = plan.node('plant_node').parameters
    assert plant['sensor_lateral'] == 0.1575 and plant['sensor_longitudinal'] == 0.2565 and plant['mass'] == 97.6
    rig = private_config / 'rigs' / 'costa_vehicle.yaml'
    rig.write_text(rig.read_text().replace('name: costa_vehicle', 'name: costa_vehicle\nextends: costa_vehicle_colocated'))
    assert _error('config/scenarios/costa_roll_step.yaml') == \
        "rig.extends: 'costa_vehicle_colocated' extends itself " \
        "(costa_vehicle_colocated -> costa_vehicle -> costa_vehicle_colocated)"


def test_controller_type_and_the_set_shape_are_checked(private_config):
    controllers = private_config / 'controllers' / 'costa_hinf_rigid.yaml'
    text = controllers.read_text()
    controllers.write_text(text.replace('heave: {type: hinf', 'heave: {type: lqg'))
    assert _error('config/scenarios/costa_sensor_offset_hinf.yaml') == \
        "controllers.controllers.heave.type: 'lqg' is not a registered controller type " \
        "(entry points maglev.controller_types: hinf, lead, pid, rlq, state_feedback)"
    controllers.write_text(text.replace('dofs: [heave, roll, pitch]', 'dofs: [heave, roll]'))
    assert _error('config/scenarios/costa_sensor_offset_hinf.yaml').startswith(
        "controllers.dofs: ['heave', 'roll'] is not a controller set of the ems_vehicle rig")
    controllers.write_text(text.replace('type: min_max', 'type: pass_through'))
    assert _error('config/scenarios/costa_sensor_offset_hinf.yaml') == \
        "controllers.allocation.type: 'pass_through' is not one of 'min_max'"


def test_the_ball_rig_refuses_what_it_does_not_have(scenario_file):
    assert _error(scenario_file('mota_ball_redesign', coil_kv=[7.2e-4] * 4)) == \
        'coil_kv: is not available on the levitated_ball rig'
    assert _error(scenario_file('mota_ball_redesign', initial={'roll': 0.01})).startswith(
        'initial.roll: unknown key')
    assert _error(scenario_file('mota_ball_redesign', controllers='costa_rlq_nonrigid')).startswith(
        "controllers.dofs: ['heave', 'roll', 'pitch', 'torsion'] is not a controller set of the levitated_ball rig")


def test_rise_limits_must_rise_inside_0_1(scenario_file):
    bad = {'reference_step': {'signal': 'pitch', 'time_s': 1.0, 'rise_limits': [0.9, 0.1]}}
    assert _error(scenario_file('rabelo_beam_small_step', metrics=bad)) == \
        'metrics.reference_step.rise_limits: [0.9, 0.1] must rise (e.g. [0.1, 0.9])'
    bad['reference_step']['rise_limits'] = [0.1, 1.5]
    assert _error(scenario_file('rabelo_beam_small_step', metrics=bad)).startswith(
        'metrics.reference_step.rise_limits[1]: 1.5 is outside the allowed range')


def test_single_coil_rigs_name_their_bad_fields(private_config, scenario_file):
    rig = private_config / 'rigs' / 'mota_ball.yaml'
    text = rig.read_text()
    rig.write_text(text + 'measurement:\n  control_rate_hz: 50.0\n')
    assert _error(scenario_file('mota_ball_redesign')) == \
        'rig.measurement.control_rate_hz: is set by the scenario and the sensors, not by the rig'
    rig.write_text(text.replace('channel_ids: [gap_1]', 'channel_ids: []'))
    assert _error(scenario_file('mota_ball_redesign')) == \
        'rig.position_sensors.channel_ids: [] must name the one sensor'
    controllers = private_config / 'controllers' / 'mota_ball_redesign.yaml'
    rig.write_text(text)
    controllers.write_text(controllers.read_text().replace('dofs: [heave]', 'dofs: 3'))
    assert _error(scenario_file('mota_ball_redesign')) == 'controllers.dofs: 3 must be a list of coordinate names'


def test_the_plate_rig_refuses_what_it_does_not_have(scenario_file):
    assert _error(scenario_file('dasilva_plate_decoupled', sensor_faults={'gap_1': []})) == \
        'sensor_faults: is not available on the triangular_plate rig'
    assert _error(scenario_file('dasilva_plate_decoupled', initial={'torsion': 0.01})).startswith(
        'initial.torsion: unknown key')
    assert _error(scenario_file('dasilva_plate_decoupled', controllers='costa_rlq_nonrigid')).startswith(
        "controllers.dofs: ['heave', 'roll', 'pitch', 'torsion'] is not a controller set of the triangular_plate rig")
    assert _error(scenario_file('dasilva_plate_one_point', initial={'heave': 0.0205, 'roll': -0.00666})).startswith(
        'plant_node.initial_position: puts magnet 2 at a gap of')


def test_a_design_or_explicit_values_is_a_named_choice_not_a_magic_value():
    from maglev_common.parameters import resolve
    from maglev_controllers.config import (ALLOCATION_PARAMETERS, HINF_PARAMETERS, RLQ_PARAMETERS, build_allocation,
                                           build_hinf, build_rlq)
    rlq = resolve(RLQ_PARAMETERS, {'dof': 'heave', 'actuation': 'on_arrival', 'gains': [1.0e4, -500.0, 1.0e5]},
                  'rlq_node')
    with pytest.raises(ConfigError, match='rlq_node.gains: are only used with design: explicit'):
        build_rlq(rlq)
    explicit = build_rlq(dict(rlq, design='explicit'))
    assert explicit.design is None and explicit.law.gains == (1.0e4, -500.0, 1.0e5)
    with pytest.raises(ConfigError, match='rlq_node.gains: has 0 elements; design: explicit with actuation: '
                                          'on_arrival needs 3'):
        build_rlq(dict(rlq, design='explicit', gains=[]))
    with pytest.raises(ConfigError, match='rlq_node.gains: has 3 elements; design: explicit with actuation: '
                                          r'next_tick needs 4 \(K1..K4\)'):
        build_rlq(dict(rlq, design='explicit', actuation='next_tick'))
    designed = build_rlq(dict(rlq, gains=[]))
    assert designed.design is not None and designed.law.gains == designed.design.gains
    hinf = resolve(HINF_PARAMETERS, {'dof': 'heave', 'inertia': 97.6}, 'hinf_node')
    with pytest.raises(ConfigError, match='hinf_node.gain: is only used with gain_rule: explicit'):
        build_hinf(dict(hinf, gain=1e8))
    with pytest.raises(ConfigError, match=r'hinf_node.gain: 0.0 must be > 0 with gain_rule: explicit'):
        build_hinf(dict(hinf, gain_rule='explicit'))
    assert build_hinf(dict(hinf, gain_rule='explicit', gain=1e8)).law.gain == 1e8
    assert build_hinf(hinf).law.gain == build_hinf(hinf).design.gain
    allocation = resolve(ALLOCATION_PARAMETERS, {'magnet_geometry': [1.0] * 16}, 'allocation_node')
    with pytest.raises(ConfigError, match='allocation_node.magnet_geometry: is only used with geometry: explicit'):
        build_allocation(allocation)
    with pytest.raises(ConfigError, match='allocation_node.geometry: explicit is for method exact_inverse'):
        build_allocation(dict(allocation, geometry='explicit', method='min_max', dofs=['heave', 'roll', 'pitch']))
