"""Parameters of the sensor and measurement nodes, and the objects they build.

Defaults are the seed-001 vehicle: gap sensors of Annex B (eqs. B.3-B.6),
ADXL105 accelerometers of Table 2.1/2.2, the CAD 12/36 A/D ranges, and the
measurement processing of sec. 2.3-2.5 and 3.4.
"""

import math

from maglev_common.coordinates import CORNER_ACCELS, CORNER_GAPS, VEHICLE_DOFS, four_corner_geometry
from maglev_common.parameters import ParameterSpec as P
from maglev_common.schedule import StepSchedule
from maglev_common.topics import POSITION_SENSOR_VOLTS
from maglev_common.validation import ConfigError

from .accelerometer import AccelerometerArray
from .adc import AdcChannel
from .barrier_sensor import LightBarrierArray
from .channel_health import ChannelHealth
from .faults import ChannelFaults
from .gap_sensor import GapSensorArray
from .hall_sensor import HallSensor
from .position_measurement import PositionMeasurement

GAP_CHANNELS = list(CORNER_GAPS)
ACCEL_CHANNELS = list(CORNER_ACCELS)
#: Annex B calibration lines, gap = slope * volts + offset (B.3-B.6 in SI units).
GAP_SLOPES = [0.83e-3, 0.79e-3, 0.83e-3, 0.83e-3]
GAP_OFFSETS = [-0.2e-3, -1.3e-3, 0.0, 0.1e-3]
#: Table 2.2 sensitivities (the Pascal code has 0.90 for sensor 4: erratum 5).
ACCEL_SENSITIVITIES = [0.88, 0.90, 0.88, 0.89]

def _sensor_array_parameters(daq_channels, adc_high, channels):
    """A/D range, ideal switch, noise seed and per-channel faults of a sensor array."""
    return [
        P('adc_low', 0.0, f'A/D input range, low end (CAD 12/36 channels {daq_channels})', 'V', -100.0, 100.0),
        P('adc_high', adc_high, 'A/D input range, high end', 'V', -100.0, 100.0),
        P('adc_bits', 12, 'A/D resolution', 'bit', 0, 24),
        P('ideal', False, 'true: no noise, no clipping, no quantisation'),
        P('noise_seed', 1, 'seed of the noise generator (reproducible runs)', '', 0, 2 ** 31 - 1),
    ] + [p for ch in channels for p in (
        P(f'fault.{ch}.times_s', [], f'instants of the {ch} fault steps', 's', 0.0, 1e6),
        P(f'fault.{ch}.kinds', [], f'{ch} from each instant on: ok, stuck or dropout', strings=True))]


def _faults(values, name):
    schedules = {}
    for i, ch in enumerate(values['channel_ids']):
        times = values.get(f'fault.{ch}.times_s', [])
        if times or values.get(f'fault.{ch}.kinds', []):
            schedules[i] = (times, values[f'fault.{ch}.kinds'])
    return ChannelFaults(f'{name}.fault', schedules)


GAP_SENSOR_PARAMETERS = [
    P('channel_ids', GAP_CHANNELS, 'channel id of each gap sensor'),
    P('slopes', GAP_SLOPES, 'calibration slope of each sensor (Annex B)', 'm/V', 1e-6, 1.0),
    P('offsets', GAP_OFFSETS, 'calibration offset of each sensor (Annex B)', 'm', -0.1, 0.1),
    P('noise_volts', 0.0, 'white output noise, standard deviation (the seed used no filter)', 'V',
      0.0, 10.0),
] + _sensor_array_parameters('0-3', 10.0, GAP_CHANNELS)

ACCELEROMETER_PARAMETERS = [
    P('channel_ids', ACCEL_CHANNELS, 'channel id of each accelerometer'),
    P('sensitivities', ACCEL_SENSITIVITIES, 'true sensitivity of each sensor (Table 2.2)', 'V/g',
      0.01, 100.0),
    P('rest_volts', [2.5, 2.5, 2.5, 2.5], 'output at rest under 1 g (trimmed to 2.5 V)', 'V', 0.0, 10.0),
    P('noise_density', 225e-6, 'input-referred noise density (Table 2.1)', 'g/sqrt(Hz)', 0.0, 1.0),
    P('bandwidth_hz', 1.0e4, 'noise bandwidth (Table 2.1)', 'Hz', 1.0, 1e6),
    P('gravity', 9.807, 'gravitational acceleration', 'm/s^2', 0.0, 100.0),
] + _sensor_array_parameters('12-15', 5.0, ACCEL_CHANNELS)

MEASUREMENT_PARAMETERS = [
    P('control_rate_hz', 1000.0, 'rate of the samples; the velocity filter is discretised for it',
      'Hz', 1.0, 1e5),
    P('dof_names', list(VEHICLE_DOFS), 'coordinates published on dof_state'),
    P('gap_channel_ids', GAP_CHANNELS, 'expected channel ids on gap_sensors/volts'),
    P('accel_channel_ids', ACCEL_CHANNELS, 'expected channel ids on accelerometers/volts'),
    P('gap_slopes', GAP_SLOPES, 'calibration slope used to convert volts to metres', 'm/V', 1e-6, 1.0),
    P('gap_offsets', GAP_OFFSETS, 'calibration offset used to convert volts to metres', 'm', -0.1, 0.1),
    P('accel_sensitivities', ACCEL_SENSITIVITIES, 'sensitivity assumed for each accelerometer', 'V/g',
      0.01, 100.0),
    P('sensor_lateral', 0.2485, 'b/2, gap sensors to the x axis', 'm', 0.0, 10.0),
    P('sensor_longitudinal', 0.2565, 'l/2, gap sensors to the y axis', 'm', 0.0, 10.0),
    P('cutoff_rad_s', 8.0, 'w_c of the high-pass + integrator velocity estimate (0: integrator)',
      'rad/s', 0.0, 1e4),
    P('velocity_filter', 'tustin', 'tustin: 1/(s + cutoff_rad_s) discretised by Tustin at control_rate_hz in the '
      'node, with python-control; handed_over: the same discretisation made by the runner (maglev run), its '
      'coefficients in velocity_filter.numerator and velocity_filter.denominator (checked against cutoff_rad_s '
      'and control_rate_hz)', choices=('tustin', 'handed_over')),
    P('velocity_filter.numerator', [], 'b0, b1 of the discrete velocity filter, descending powers of z '
      '(velocity_filter: handed_over)', 's'),
    P('velocity_filter.denominator', [], 'a0 = 1, a1 of the discrete velocity filter (velocity_filter: '
      'handed_over)'),
    P('reference_time_s', 0.2, 'start-up window averaging the accelerometers at rest (eq. 2.4)', 's',
      0.0, 60.0),
    P('gravity', 9.807, 'gravitational acceleration', 'm/s^2', 0.0, 100.0),
    P('input_timeout_s', 0.5, 'wall time an input may lag the other before it is reported lost', 's',
      0.001, 60.0),
    P('gap_dead_volts', 0.05, 'a gap-sensor reading at or below this is a dead channel (a lost signal)', 'V',
      -100.0, 100.0),
    P('gap_dead_time_s', 0.0, 'how long gap readings stay at or below gap_dead_volts before the channel is '
      'dead (0: the first one)', 's', 0.0, 60.0),
    P('gap_dead_step_volts', 3.0, 'the least one-sample drop into the dead band that is a lost signal (a corner '
      'driven past its sensor\'s range gets there gradually)', 'V', 0.0, 100.0),
    P('gap_clipped_volts', 9.99, 'a gap-sensor reading at or above this is clipped by the A/D, never frozen '
      '(the 0-10 V, 12-bit top code reads 9.9976 V)', 'V', -100.0, 100.0),
    P('accel_dead_volts', 0.05, 'an accelerometer reading at or below this is a dead channel', 'V',
      -100.0, 100.0),
    P('accel_dead_time_s', 0.02, 'how long accelerometer readings stay at or below accel_dead_volts before the '
      'channel is dead (an impact on the stops rails them for one sample)', 's', 0.0, 60.0),
    P('accel_dead_step_volts', 0.0, 'the least one-sample drop into the dead band that is a lost signal', 'V',
      0.0, 100.0),
    P('accel_clipped_volts', 4.99, 'an accelerometer reading at or above this is clipped by the A/D '
      '(the 0-5 V, 12-bit top code reads 4.9988 V)', 'V', -100.0, 100.0),
    P('frozen_samples', 20, 'identical readings in a row that make a frozen channel (0: no check; '
      'noise-free sensors give no evidence)', 'samples', 0, 1000000),
] + [p for ch in GAP_CHANNELS for p in (
    P(f'gap_offset.{ch}.times_s', [], f'instants of the {ch} measurement offset steps', 's', 0.0, 1e6),
    P(f'gap_offset.{ch}.values_m', [], f'offset added to the measured {ch} from each instant on', 'm',
      -0.1, 0.1))]


def _adc(values, name):
    if values['ideal']:
        return None
    if values['adc_high'] <= values['adc_low']:
        raise ConfigError(f'{name}.adc_high', f'must be above adc_low ({values["adc_low"]:g} V)')
    return AdcChannel(values['adc_low'], values['adc_high'], values['adc_bits'], field=name)


def _same_length(name, values, keys):
    n = len(values[keys[0]])
    for key in keys[1:]:
        if len(values[key]) != n:
            raise ConfigError(f'{name}.{key}', f'has {len(values[key])} elements, {keys[0]} has {n}')


def build_gap_sensors(values):
    """A :class:`GapSensorArray` from validated gap_sensor_node parameters."""
    _same_length('gap_sensor_node', values, ('channel_ids', 'slopes', 'offsets'))
    return GapSensorArray(slopes=values['slopes'], offsets=values['offsets'],
                          noise_volts=0.0 if values['ideal'] else values['noise_volts'],
                          adc=_adc(values, 'gap_sensor_node'), seed=values['noise_seed'],
                          faults=_faults(values, 'gap_sensor_node'))


def build_accelerometers(values):
    """An :class:`AccelerometerArray` from validated accelerometer_node parameters."""
    _same_length('accelerometer_node', values, ('channel_ids', 'sensitivities', 'rest_volts'))
    return AccelerometerArray(sensitivities=values['sensitivities'], rest_volts=values['rest_volts'],
                              noise_density=0.0 if values['ideal'] else values['noise_density'],
                              bandwidth_hz=values['bandwidth_hz'], gravity=values['gravity'],
                              adc=_adc(values, 'accelerometer_node'), seed=values['noise_seed'],
                              faults=_faults(values, 'accelerometer_node'))


def hand_over_measurement(values):
    """``values`` (validated measurement_node parameters) with the velocity filter discretised here
    (``velocity_filter: handed_over``): what the runner gives the node, whose process then imports no
    python-control.  The node checks the coefficients against its ``cutoff_rad_s`` and
    ``control_rate_hz``; a run's params file keeps ``velocity_filter: handed_over`` with them, so that a
    change of either needs ``velocity_filter: tustin`` (the check names the mismatch).
    """
    from .measurement import velocity_filter_coefficients
    if values['velocity_filter'] == 'handed_over':
        return values
    numerator, denominator = velocity_filter_coefficients(values['cutoff_rad_s'], values['control_rate_hz'])
    return {**values, 'velocity_filter': 'handed_over', 'velocity_filter.numerator': list(numerator),
            'velocity_filter.denominator': list(denominator)}


def build_measurement(values):
    """A :class:`MeasurementProcessor` from validated measurement_node parameters.

    With ``velocity_filter: tustin`` the velocity filter is discretised with python-control (imported
    by :mod:`~maglev_sensors.measurement` only then, ~1.2 s); with ``handed_over`` its given
    coefficients are checked and used.
    """
    from .measurement import MeasurementProcessor, check_velocity_filter
    velocity_filter = None
    coefficients = values['velocity_filter.numerator'], values['velocity_filter.denominator']
    if values['velocity_filter'] == 'handed_over':
        velocity_filter = check_velocity_filter(*coefficients, values['cutoff_rad_s'], values['control_rate_hz'],
                                                'measurement_node.velocity_filter')
    elif any(coefficients):
        raise ConfigError('measurement_node.velocity_filter', 'tustin computes the coefficients: '
                                                              'velocity_filter.numerator and .denominator are '
                                                              'only used with velocity_filter: handed_over')
    _same_length('measurement_node', values,
                 ('gap_channel_ids', 'accel_channel_ids', 'gap_slopes', 'gap_offsets', 'accel_sensitivities'))
    dofs = tuple(values['dof_names'])
    allowed = VEHICLE_DOFS
    if dofs not in (allowed, allowed[:3]):
        raise ConfigError('measurement_node.dof_names', f'must be {list(allowed[:3])} or {list(allowed)}')
    geometry = four_corner_geometry(values['sensor_lateral'], values['sensor_longitudinal'], dofs)
    schedules = {}
    for i, ch in enumerate(values['gap_channel_ids']):
        key = f'gap_offset.{ch}.times_s'
        if values.get(key):
            schedules[i] = StepSchedule(f'measurement_node.gap_offset.{ch}', 0.0, values[key],
                                        values[f'gap_offset.{ch}.values_m'])
    gap_health, accel_health = [
        ChannelHealth(names=values[f'{kind}_channel_ids'], dead_volts=values[f'{kind}_dead_volts'],
                      clipped_volts=values[f'{kind}_clipped_volts'], frozen_samples=values['frozen_samples'],
                      dead_samples=max(1, math.ceil(values[f'{kind}_dead_time_s'] * values['control_rate_hz'] - 1e-9)),
                      dead_step_volts=values[f'{kind}_dead_step_volts'], field=f'measurement_node.{kind}_')
        for kind in ('gap', 'accel')]
    return MeasurementProcessor(
        gap_slopes=values['gap_slopes'], gap_offsets=values['gap_offsets'],
        accel_sensitivities=values['accel_sensitivities'], sensor_geometry=geometry,
        sample_rate_hz=values['control_rate_hz'], cutoff_rad_s=values['cutoff_rad_s'],
        reference_time_s=max(values['reference_time_s'], 1e-9), gravity=values['gravity'],
        gap_offsets_schedule=schedules, gap_health=gap_health, accel_health=accel_health,
        velocity_filter=velocity_filter)


#: Light barrier of the ball rig (seed 002 gives no characteristic: assumed values).
BARRIER_PARAMETERS = [
    P('channel_ids', ['gap_1'], 'channel id of each barrier'),
    P('window_low', [7e-3], 'gap at which each beam window starts', 'm', -1.0, 1.0),
    P('window_height', [10e-3], 'height of each beam window', 'm', 1e-6, 1.0),
    P('dark_volts', [0.1], 'receiver output with the window blocked (cut-off)', 'V', -100.0, 100.0),
    P('light_volts', [4.5], 'receiver output with the window clear (saturation)', 'V', -100.0, 100.0),
    P('noise_volts', 0.002, 'white output noise, standard deviation', 'V', 0.0, 10.0),
    P('adc_low', 0.0, 'A/D input range, low end', 'V', -100.0, 100.0),
    P('adc_high', 5.0, 'A/D input range, high end', 'V', -100.0, 100.0),
    P('adc_bits', 12, 'A/D resolution', 'bit', 0, 24),
    P('ideal', False, 'true: no noise, no clipping, no quantisation'),
    P('noise_seed', 1, 'seed of the noise generator (reproducible runs)', '', 0, 2 ** 31 - 1),
]

POSITION_MEASUREMENT_PARAMETERS = [
    P('control_rate_hz', 100.0, 'rate of the samples (the velocity difference uses it)', 'Hz', 1.0, 1e5),
    P('input_topic', POSITION_SENSOR_VOLTS, 'SensorSample topic of the position sensors'),
    P('channel_ids', ['gap_1'], 'expected channel ids on the input topic; published on gap_state'),
    P('dof_names', ['heave'], 'coordinates published on dof_state'),
    P('slopes', [10e-3 / 4.4], 'calibration slope of each channel, gap = slope * volts + offset', 'm/V',
      -1.0, 1.0),
    P('offsets', [7e-3 - 0.1 * 10e-3 / 4.4], 'calibration offset of each channel', 'm', -1.0, 1.0),
    P('sensor_geometry', [1.0], 'S row by row (channels x coordinates): gap = S q', '', -100.0, 100.0),
]


def _length(name, values, key, n):
    if len(values[key]) != n:
        raise ConfigError(f'{name}.{key}', f'has {len(values[key])} elements, {n} are required')


def build_barriers(values):
    """A :class:`LightBarrierArray` from validated barrier_sensor_node parameters."""
    n = len(values['channel_ids'])
    for key in ('window_low', 'window_height', 'dark_volts', 'light_volts'):
        _length('barrier_sensor_node', values, key, n)
    return LightBarrierArray(window_low=values['window_low'], window_height=values['window_height'],
                             dark_volts=values['dark_volts'], light_volts=values['light_volts'],
                             noise_volts=0.0 if values['ideal'] else values['noise_volts'],
                             adc=_adc(values, 'barrier_sensor_node'), seed=values['noise_seed'])


def build_position_measurement(values):
    """A :class:`PositionMeasurement` from validated position_measurement_node parameters."""
    n, m = len(values['channel_ids']), len(values['dof_names'])
    for key in ('slopes', 'offsets'):
        _length('position_measurement_node', values, key, n)
    _length('position_measurement_node', values, 'sensor_geometry', n * m)
    rows = [values['sensor_geometry'][i * m:(i + 1) * m] for i in range(n)]
    return PositionMeasurement(values['slopes'], values['offsets'], rows, values['control_rate_hz'])


#: Seed 000 Table 5: Hall output against the beam angle (simulated "measurements" of the seed).
HALL_TABLE_ANGLES = [-0.029, -0.022, -0.019, -0.014, -0.009, -0.004, 0.004, 0.009, 0.013, 0.015, 0.019, 0.022,
                     0.024, 0.026, 0.028]
HALL_TABLE_VOLTS = [1.003, 1.129, 1.238, 1.315, 1.413, 1.545, 1.711, 1.833, 1.961, 2.020, 2.094, 2.165, 2.251,
                    2.298, 2.313]

HALL_PARAMETERS = [
    P('channel_ids', ['hall_1'], 'channel id of the sensor'),
    P('calibration_angles', HALL_TABLE_ANGLES, 'calibration angles, increasing (Table 5)', 'rad', -1.0, 1.0),
    P('calibration_volts', HALL_TABLE_VOLTS, 'output at each calibration angle (Table 5)', 'V', -100.0, 100.0),
    P('coil_crosstalk', 0.0, 'output per ampere of coil current: the coil field the sensor also sees', 'V/A',
      -100.0, 100.0),
    P('noise_volts', 0.0, 'white output noise, standard deviation', 'V', 0.0, 10.0),
    P('supply_volts', 5.0, 'supply: the output is clipped to 0..supply', 'V', 0.0, 100.0),
    P('adc_low', 0.0, 'A/D input range, low end', 'V', -100.0, 100.0),
    P('adc_high', 5.0, 'A/D input range, high end', 'V', -100.0, 100.0),
    P('adc_bits', 10, 'A/D resolution', 'bit', 0, 24),
    P('ideal', False, 'true: the least-squares line itself (the seed\'s pure gain 23.58 V/rad), no noise, no '
      'crosstalk, no clipping, no quantisation'),
    P('noise_seed', 1, 'seed of the noise generator (reproducible runs)', '', 0, 2 ** 31 - 1),
]


def build_hall(values):
    """A :class:`HallSensor` from validated hall_sensor_node parameters."""
    if len(values['channel_ids']) != 1:
        raise ConfigError('hall_sensor_node.channel_ids', 'one channel (the beam has one sensor)')
    ideal = values['ideal']
    return HallSensor(calibration_angles=values['calibration_angles'], calibration_volts=values['calibration_volts'],
                      coil_crosstalk=0.0 if ideal else values['coil_crosstalk'],
                      noise_volts=0.0 if ideal else values['noise_volts'],
                      supply_volts=1e9 if ideal else values['supply_volts'], adc=_adc(values, 'hall_sensor_node'),
                      seed=values['noise_seed'], linear=ideal)
