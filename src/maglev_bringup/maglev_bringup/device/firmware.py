"""The DAQ firmware's portable core (``firmware/core``, C11), loaded on the host with ctypes.

The device emulator and the lockstep device twin run the firmware's own logic through this
binding: its frame decoder, its encoder, and its device (ticks, start handshake, watchdog,
actuation; ``firmware/core/device.h`` says how a hardware layer drives it).  The library is
``lib/libmaglev_daq.so`` of the ``maglev_firmware`` package (``firmware/CMakeLists.txt``, built
by colcon with the workspace: ``./setup.sh``), found through the ament index, or the file
``MAGLEV_DAQ_LIBRARY`` names.  The ctypes structures below mirror the C ones and are checked
against the library's own sizes and offsets when it is loaded.
"""

import ctypes
import os
from functools import lru_cache

from maglev_common.validation import ConfigError
from maglev_hardware.protocol import Frame, LinkStatistics

MAX_PAYLOAD = 255
MAX_FRAME = 6 + MAX_PAYLOAD + 2
MAX_CHANNELS = 64
MAX_COILS = 64
DECODER_CAPACITY = 512
NEXT_TICK, ON_ARRIVAL = 0, 1
IDLE, HANDSHAKE, RUNNING = 0, 1, 2

# The flags a call returns (device.h: enum mlv_flags).
TX, TICK, CLOCK_START, APPLIED, LATE, REFUSED, STARTED, STOPPED, TRIPPED = (1 << i for i in range(9))


class _Frame(ctypes.Structure):
    _fields_ = [('kind', ctypes.c_uint8), ('seq', ctypes.c_uint16), ('length', ctypes.c_uint8),
                ('payload', ctypes.c_uint8 * MAX_PAYLOAD)]


class _Info(ctypes.Structure):
    _fields_ = [('version', ctypes.c_uint8), ('channels', ctypes.c_uint8), ('coils', ctypes.c_uint8),
                ('adc_bits', ctypes.c_uint8), ('dac_bits', ctypes.c_uint8), ('rate_mhz', ctypes.c_uint32),
                ('adc_low_mv', ctypes.c_int16), ('adc_high_mv', ctypes.c_int16),
                ('dac_low_mv', ctypes.c_int16), ('dac_high_mv', ctypes.c_int16)]


class _LinkStats(ctypes.Structure):
    _fields_ = [(name, ctypes.c_uint32) for name in ('frames', 'crc_errors', 'skipped_bytes', 'lost_frames')]


class _Decoder(ctypes.Structure):
    _fields_ = [('buffer', ctypes.c_uint8 * DECODER_CAPACITY), ('length', ctypes.c_size_t),
                ('have_seq', ctypes.c_int), ('next_seq', ctypes.c_uint16), ('stats', _LinkStats)]


class _Config(ctypes.Structure):
    _fields_ = [('info', _Info), ('actuation', ctypes.c_uint8)] + \
               [(name, ctypes.c_uint32) for name in ('watchdog_ticks', 'startup_ticks', 'arm_commands',
                                                    'handshake_ticks', 'resend_periods',
                                                    'handshake_watchdog_periods')] + \
               [('initial_codes', ctypes.c_uint16 * MAX_COILS)]


class _Counts(ctypes.Structure):
    _fields_ = [(name, ctypes.c_uint32) for name in ('samples_sent', 'commands_taken', 'commands_late',
                                                    'commands_refused', 'missed_deadlines')]


class _Device(ctypes.Structure):
    _fields_ = [('config', _Config)] + \
               [(name, ctypes.c_uint8) for name in ('mode', 'streaming', 'sampled', 'answered', 'has_pending',
                                                   'last_missed', 'tripped')] + \
               [(name, ctypes.c_uint32) for name in ('tick', 'tripped_tick', 'since_command', 'in_time',
                                                    'periods_waiting', 'periods_unanswered', 'last_command_tick')] + \
               [('seq', ctypes.c_uint16), ('outputs', ctypes.c_uint16 * MAX_COILS),
                ('pending', ctypes.c_uint16 * MAX_COILS), ('sample_payload', ctypes.c_uint8 * MAX_PAYLOAD),
                ('sample_length', ctypes.c_uint8), ('counts', _Counts), ('tx', ctypes.c_uint8 * MAX_FRAME),
                ('tx_length', ctypes.c_uint16)]


def library_path():
    """Path of the host build of the core: ``MAGLEV_DAQ_LIBRARY``, else the installed ``maglev_firmware``'s."""
    if os.environ.get('MAGLEV_DAQ_LIBRARY'):
        return os.environ['MAGLEV_DAQ_LIBRARY']
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_prefix
        return os.path.join(get_package_prefix('maglev_firmware'), 'lib', 'libmaglev_daq.so')
    except (ImportError, PackageNotFoundError):
        raise ConfigError('firmware.library', 'the maglev_firmware package is not installed (no '
                                              'lib/libmaglev_daq.so in AMENT_PREFIX_PATH): build the workspace '
                                              '(./setup.sh, or colcon build with firmware/ among its packages), or '
                                              'set MAGLEV_DAQ_LIBRARY') from None


@lru_cache(maxsize=None)
def library():
    """The loaded core, its functions typed and its structures checked against the C layout."""
    path = library_path()
    if not os.path.isfile(path):
        raise ConfigError('firmware.library', f'{path} not found: build the workspace (./setup.sh)')
    lib = ctypes.CDLL(path)
    size, u8p = ctypes.c_size_t, ctypes.POINTER(ctypes.c_uint8)
    signatures = {
        'mlv_crc16': (ctypes.c_uint16, [u8p, size]),
        'mlv_encode': (size, [ctypes.c_uint8, ctypes.c_uint16, u8p, size, u8p]),
        'mlv_info_payload': (size, [ctypes.POINTER(_Info), u8p]),
        'mlv_decoder_init': (None, [ctypes.POINTER(_Decoder)]),
        'mlv_decoder_write': (size, [ctypes.POINTER(_Decoder), u8p, size]),
        'mlv_decoder_next': (ctypes.c_int, [ctypes.POINTER(_Decoder), ctypes.POINTER(_Frame)]),
        'mlv_device_init': (ctypes.c_int, [ctypes.POINTER(_Device), ctypes.POINTER(_Config)]),
        'mlv_device_on_frame': (ctypes.c_uint, [ctypes.POINTER(_Device), ctypes.POINTER(_Frame)]),
        'mlv_device_on_period': (ctypes.c_uint, [ctypes.POINTER(_Device)]),
        'mlv_device_sample': (ctypes.c_uint, [ctypes.POINTER(_Device), ctypes.POINTER(ctypes.c_int16)]),
    }
    for name, (restype, argtypes) in signatures.items():
        function = getattr(lib, name)
        function.restype, function.argtypes = restype, argtypes
    layout = {'frame': ctypes.sizeof(_Frame), 'decoder': ctypes.sizeof(_Decoder),
              'decoder_stats': _Decoder.stats.offset, 'config': ctypes.sizeof(_Config),
              'device': ctypes.sizeof(_Device), 'device_outputs': _Device.outputs.offset,
              'device_counts': _Device.counts.offset, 'device_tx': _Device.tx.offset}
    for name, python in layout.items():
        function = getattr(lib, f'mlv_layout_{name}')
        function.restype = size
        if function() != python:
            raise ConfigError('firmware.library', f'{path}: {name} is {function()} bytes in C, {python} in the '
                                                  'binding (rebuild the workspace: ./setup.sh)')
    return lib


def _bytes(data):
    return (ctypes.c_uint8 * max(1, len(data))).from_buffer_copy(bytes(data) or b'\0')


def crc16(data):
    """CRC-16/CCITT-FALSE of ``data`` as the firmware computes it."""
    return library().mlv_crc16(_bytes(data), len(data))


def encode(kind, seq, payload=b''):
    """The bytes of one frame, as the firmware encodes it."""
    out = (ctypes.c_uint8 * MAX_FRAME)()
    n = library().mlv_encode(kind, seq & 0xFFFF, _bytes(payload), len(payload), out)
    if n == 0:
        raise ConfigError('protocol.payload', f'{len(payload)} bytes exceed {MAX_PAYLOAD}')
    return bytes(out[:n])


def _info(info):
    """The C ``mlv_info`` of a :class:`~maglev_hardware.protocol.DeviceInfo` (ranges in mV, rate in mHz)."""
    return _Info(info.version, info.channels, info.coils, info.adc_bits, info.dac_bits, round(info.rate_hz * 1000.0),
                 round(info.adc_range[0] * 1000.0), round(info.adc_range[1] * 1000.0),
                 round(info.dac_range[0] * 1000.0), round(info.dac_range[1] * 1000.0))


def info_payload(info):
    """INFO payload of a :class:`~maglev_hardware.protocol.DeviceInfo`, as the firmware encodes it."""
    out = (ctypes.c_uint8 * 17)()
    n = library().mlv_info_payload(ctypes.byref(_info(info)), out)
    return bytes(out[:n])


class FrameDecoder:
    """The firmware's decoder: bytes in, :class:`~maglev_hardware.protocol.Frame` s out (the host's
    :class:`~maglev_hardware.protocol.FrameDecoder` does the same; the firmware tests hold them to it)."""

    def __init__(self):
        self._lib = library()
        self._decoder = _Decoder()
        self._frame = _Frame()
        # The references every call passes, made once (the emulator feeds every read of its port).
        self._decoder_ref, self._frame_ref = ctypes.byref(self._decoder), ctypes.byref(self._frame)
        self._lib.mlv_decoder_init(self._decoder_ref)

    def feed(self, data):
        """Add received bytes; returns the complete frames they finish, in order."""
        frames, data = [], bytes(data)
        while data:
            taken = self._lib.mlv_decoder_write(self._decoder_ref, _bytes(data), len(data))
            data = data[taken:]
            while self._lib.mlv_decoder_next(self._decoder_ref, self._frame_ref):
                frame = self._frame
                frames.append(Frame(frame.kind, frame.seq, ctypes.string_at(frame.payload, frame.length)))
        return frames

    @property
    def stats(self):
        """:class:`~maglev_hardware.protocol.LinkStatistics` of the bytes fed so far."""
        s = self._decoder.stats
        return LinkStatistics(frames=s.frames, crc_errors=s.crc_errors, skipped_bytes=s.skipped_bytes,
                              lost_frames=s.lost_frames)


class DeviceCore:
    """The firmware's device logic (``firmware/core/device.h``), driven as its hardware layer does.

    Parameters
    ----------
    info : maglev_hardware.protocol.DeviceInfo
        What INFO reports (channels, coils, converters, rate).
    actuation : int
        :data:`NEXT_TICK` or :data:`ON_ARRIVAL`.
    watchdog_ticks, startup_ticks, arm_commands, handshake_ticks, resend_periods, handshake_watchdog_periods : int
        The timing constants, in ticks (device.h).
    initial_codes : sequence of int
        The D/A codes from reset to the first command, one per coil.
    """

    def __init__(self, info, actuation, watchdog_ticks, startup_ticks, arm_commands, handshake_ticks,
                 resend_periods, handshake_watchdog_periods, initial_codes):
        self._lib = library()
        if not 1 <= info.channels <= MAX_CHANNELS or not 1 <= info.coils <= MAX_COILS:
            raise ConfigError('device', f'{info.channels} channels and {info.coils} coils: the firmware takes '
                                        f'1..{MAX_CHANNELS} and 1..{MAX_COILS}')
        if len(initial_codes) != info.coils:
            raise ConfigError('device.initial_codes', f'{len(initial_codes)} codes for {info.coils} coils')
        config = _Config(info=_info(info), actuation=actuation, watchdog_ticks=watchdog_ticks,
                         startup_ticks=startup_ticks, arm_commands=arm_commands, handshake_ticks=handshake_ticks,
                         resend_periods=resend_periods, handshake_watchdog_periods=handshake_watchdog_periods)
        config.initial_codes[:info.coils] = list(initial_codes)
        self._device = _Device()
        if self._lib.mlv_device_init(ctypes.byref(self._device), ctypes.byref(config)) != 0:
            raise ConfigError('device', f'the firmware refused its configuration: {info}, watchdog {watchdog_ticks}, '
                                        f'start-up {startup_ticks}, handshake {handshake_ticks}, resend '
                                        f'{resend_periods}, handshake watchdog {handshake_watchdog_periods} ticks '
                                        '(device.h: mlv_device_init)')
        self._frame = _Frame()
        self._codes = (ctypes.c_int16 * info.channels)()
        self.coils = info.coils
        # The references every call passes, made once (a tick makes three or four calls).
        self._device_ref, self._frame_ref = ctypes.byref(self._device), ctypes.byref(self._frame)
        self._tx_address = ctypes.addressof(self._device) + _Device.tx.offset

    def on_frame(self, frame):
        """Flags of a received :class:`~maglev_hardware.protocol.Frame`."""
        f = self._frame
        f.kind, f.seq, f.length = frame.kind, frame.seq, len(frame.payload)
        ctypes.memmove(f.payload, frame.payload, len(frame.payload))
        return self._lib.mlv_device_on_frame(self._device_ref, self._frame_ref)

    def on_period(self):
        """Flags of one period of the tick timer."""
        return self._lib.mlv_device_on_period(self._device_ref)

    def sample(self, codes):
        """Flags of the A/D codes of the tick that began."""
        self._codes[:] = codes
        return self._lib.mlv_device_sample(self._device_ref, self._codes)

    @property
    def tx(self):
        """The frame a call left to send (when it returned :data:`TX`)."""
        return ctypes.string_at(self._tx_address, self._device.tx_length)

    @property
    def outputs(self):
        """The D/A code of every coil in force."""
        return list(self._device.outputs[:self.coils])

    @property
    def tick(self):
        return self._device.tick

    @property
    def mode(self):
        return self._device.mode

    @property
    def streaming(self):
        return bool(self._device.streaming)

    @property
    def last_missed(self):
        """The tick that ended had no command in time."""
        return bool(self._device.last_missed)

    @property
    def tripped_tick(self):
        """The tick at which the watchdog switched the outputs off (latched until STOP), or None."""
        return self._device.tripped_tick if self._device.tripped else None

    @property
    def last_command_tick(self):
        """The tick of the latest COMMAND of the right length."""
        return self._device.last_command_tick

    @property
    def counts(self):
        """``{samples_sent, commands_taken, commands_late, commands_refused, missed_deadlines}``."""
        c = self._device.counts
        return {name: getattr(c, name) for name, _ in _Counts._fields_}
