"""Parameters of serial_driver_node (docs/hardware.md).

Defaults: the seed-001 vehicle's channels (gap_1..gap_4 on gap_sensors/volts,
accel_1..accel_4 on accelerometers/volts) and four coils at 1 kHz.
"""

from maglev_common.coordinates import CORNER_ACCELS, CORNER_GAPS
from maglev_common.parameters import ParameterSpec as P
from maglev_common.topics import ACCELEROMETER_VOLTS, GAP_SENSOR_VOLTS
from maglev_common.validation import ConfigError

DRIVER_PARAMETERS = [
    P('port', '/dev/ttyACM0', 'serial device of the DAQ (USB CDC); a pseudo-terminal for the emulator'),
    P('baud_rate', 921600, 'serial baud rate (a USB CDC port ignores it)', 'bit/s', 1200, 100_000_000),
    P('control_rate_hz', 1000.0, 'rate the device must stream at (checked against its INFO at configure)',
      'Hz', 1.0, 1e5),
    P('channel_ids', list(CORNER_GAPS + CORNER_ACCELS), 'id of each A/D channel, in the device\'s order'),
    P('channel_topics', [GAP_SENSOR_VOLTS] * 4 + [ACCELEROMETER_VOLTS] * 4,
      'SensorSample topic of each channel (channels of one topic are published together, in order)'),
    P('coils', 4, 'D/A channels (coils) the device must have', '', 1, 64),
    P('command_timeout_s', 0.03, 'wall time without a coil command after which the driver holds the safe '
      'state (latched until deactivated); short against the rig\'s open-loop instability: an EMS gap '
      'left on a held command diverges with a time constant of tens of ms', 's', 1e-4, 60.0),
    P('device_timeout_s', 0.03, 'wall time without a sample frame after which the device is reported '
      'silent and the safe state is held', 's', 1e-4, 60.0),
    P('deadline_window_s', 0.5, 'wall time over which the driver counts the ticks whose coil command did not '
      'come before the next sample (missed deadlines: the device held the previous command a period longer)',
      's', 0.01, 60.0),
    P('max_missed_fraction', 0.2, 'fraction of the ticks of deadline_window_s with a missed deadline above which '
      'the driver holds the safe state: a loop that cannot keep up stops no command, so no time-out answers it '
      '(the vehicle levitated with up to 10 % of its commands late, composed at 500 Hz; the loops lost here '
      'missed 21-23 %); 1 never trips', '', 0.0, 1.0),
    P('safe_volts', [0.0, 0.0, 0.0, 0.0], 'command of the safe state, one per coil', 'V', 0.0, 1000.0),
    P('landing_volts', [0.0, 0.0, 0.0, 0.0], 'command held while landing on deactivate (seed 001: a level '
      'that lowers the vehicle onto its pads), one per coil', 'V', 0.0, 1000.0),
    P('landing_ramp_s', 0.0, 'ramp from the last command to landing_volts on deactivate (0: a step; a '
      'ramp is open loop near the hover command, where an unstable rig tilts: the vehicle\'s corners 2 '
      'and 3 reached the rail during a 0.5 s ramp while 1 and 4 fell to the pads)', 's', 0.0, 60.0),
    P('landing_hold_s', 1.0, 'time landing_volts is held before the coils are switched off', 's', 0.0, 600.0),
    P('configure_timeout_s', 2.0, 'wall time the device has to answer HELLO at configure', 's', 0.01, 60.0),
    P('publish_clock', True, 'publish /clock from the device ticks (t_k = k / control_rate_hz): the graph '
      'runs use_sim_time on the device\'s clock, as it does on the simulated plant\'s'),
    P('clock_period_s', 5e-3, 'device time between /clock messages (at most one per tick, on the ticks that '
      'are multiples of it; the samples carry their own stamps, /clock sets only the nodes\' ROS clocks), '
      'as plant_node\'s', 's', 0.0, 10.0),
    P('frame_id', 'base_link_frd', 'frame_id of the published samples'),
    P('autostart', False, 'configure and activate at start-up (otherwise wait for lifecycle transitions)'),
]


def check_driver(values):
    """Cross-field checks of validated serial_driver_node values; returns the topics in channel order."""
    n, coils = len(values['channel_ids']), values['coils']
    if len(values['channel_topics']) != n:
        raise ConfigError('serial_driver_node.channel_topics', f'needs one topic per channel ({n})')
    for key in ('safe_volts', 'landing_volts'):
        if len(values[key]) != coils:
            raise ConfigError(f'serial_driver_node.{key}', f'needs one value per coil ({coils})')
    return list(dict.fromkeys(values['channel_topics']))
