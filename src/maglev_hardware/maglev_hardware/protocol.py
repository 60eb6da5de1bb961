"""The serial protocol between a maglev DAQ device and the host (docs/hardware.md).

A microcontroller DAQ on a USB CDC serial port streams one frame of A/D samples
per control period and receives one frame of D/A commands back.  Every frame::

    0xA5 0x5A | type (u8) | seq (u16) | length (u8) | payload (length bytes) | crc (u16)

little-endian; ``seq`` counts the sender's frames modulo 2^16 (a gap is a lost
frame); ``crc`` is CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF; Python's
``binascii.crc_hqx``) over type, seq, length and payload.  Frame types:

=========  ==============  ======================================================
type       direction       payload
=========  ==============  ======================================================
HELLO      host -> device  (none): asks for INFO
INFO       device -> host  version u8, channels u8, coils u8, adc bits u8, dac bits
                           u8, rate u32 (mHz), adc low/high i16 (mV), dac low/high
                           i16 (mV)
START      host -> device  (none): start streaming from tick 0
STOP       host -> device  (none): stop streaming, coils off
SAMPLES    device -> host  tick u32, one i16 A/D code per channel
COMMAND    host -> device  tick u32 (the sample answered), one u16 D/A code per coil
=========  ==============  ======================================================

A/D codes are signed counts of ``(high - low) / (2^bits - 1)`` volts above
``low`` minus ``2^(bits-1)`` (a 13-bit converter over +-5 V gives -4096..4095);
D/A codes are unsigned counts above ``low``.  :class:`FrameDecoder` turns a byte
stream into frames and counts what it had to drop.
"""

import binascii
import struct
from dataclasses import dataclass

from maglev_common.validation import ConfigError

SYNC = b'\xa5\x5a'
VERSION = 1
HELLO, INFO, START, STOP, SAMPLES, COMMAND = 1, 2, 3, 4, 5, 6
TYPE_NAMES = {HELLO: 'HELLO', INFO: 'INFO', START: 'START', STOP: 'STOP', SAMPLES: 'SAMPLES', COMMAND: 'COMMAND'}
_HEADER = struct.Struct('<BHB')      # type, seq, length
_INFO = struct.Struct('<BBBBBIhhhh')
MAX_PAYLOAD = 255


@dataclass(frozen=True)
class Frame:
    """One decoded frame."""

    kind: int
    seq: int
    payload: bytes


@dataclass(frozen=True)
class DeviceInfo:
    """What a device says about itself in its INFO frame (SI units)."""

    version: int
    channels: int
    coils: int
    adc_bits: int
    dac_bits: int
    rate_hz: float
    adc_range: tuple
    dac_range: tuple


def encode(kind, seq, payload=b''):
    """The bytes of one frame."""
    if len(payload) > MAX_PAYLOAD:
        raise ConfigError('protocol.payload', f'{len(payload)} bytes exceed {MAX_PAYLOAD}')
    body = _HEADER.pack(kind, seq & 0xFFFF, len(payload)) + payload
    return SYNC + body + struct.pack('<H', binascii.crc_hqx(body, 0xFFFF))


def info_payload(info):
    """INFO payload of a :class:`DeviceInfo` (ranges within +-32.767 V: they travel as i16 mV)."""
    for name, (low, high) in (('adc_range', info.adc_range), ('dac_range', info.dac_range)):
        if not -32.767 <= low < high <= 32.767:
            raise ConfigError(f'device.{name}', f'[{low:g}, {high:g}] V must rise within +-32.767 V')
    return _INFO.pack(info.version, info.channels, info.coils, info.adc_bits, info.dac_bits,
                      round(info.rate_hz * 1000.0), round(info.adc_range[0] * 1000.0),
                      round(info.adc_range[1] * 1000.0), round(info.dac_range[0] * 1000.0),
                      round(info.dac_range[1] * 1000.0))


def parse_info(payload):
    """:class:`DeviceInfo` of an INFO payload."""
    if len(payload) != _INFO.size:
        raise ConfigError('device.info', f'INFO has {len(payload)} bytes, expected {_INFO.size}')
    version, channels, coils, adc_bits, dac_bits, rate, a_low, a_high, d_low, d_high = _INFO.unpack(payload)
    return DeviceInfo(version=version, channels=channels, coils=coils, adc_bits=adc_bits, dac_bits=dac_bits,
                      rate_hz=rate / 1000.0, adc_range=(a_low / 1000.0, a_high / 1000.0),
                      dac_range=(d_low / 1000.0, d_high / 1000.0))


def samples_payload(tick, codes):
    """SAMPLES payload: the device tick and one signed A/D code per channel."""
    return struct.pack(f'<I{len(codes)}h', tick & 0xFFFFFFFF, *codes)


def command_payload(tick, codes):
    """COMMAND payload: the answered tick and one unsigned D/A code per coil."""
    return struct.pack(f'<I{len(codes)}H', tick & 0xFFFFFFFF, *codes)


def _parse_ticked(payload, code, frame):
    """``(tick, codes)`` of a payload of a u32 tick and 16-bit codes (struct ``code``: h or H)."""
    n = (len(payload) - 4) // 2
    if n < 0 or len(payload) != 4 + 2 * n:
        raise ConfigError(f'device.{frame.lower()}', f'{frame} payload of {len(payload)} bytes is not 4 + 2 n')
    values = struct.unpack(f'<I{n}{code}', payload)
    return values[0], values[1:]


def parse_samples(payload):
    """``(tick, codes)`` of a SAMPLES payload."""
    return _parse_ticked(payload, 'h', 'SAMPLES')


def parse_command(payload):
    """``(tick, codes)`` of a COMMAND payload."""
    return _parse_ticked(payload, 'H', 'COMMAND')


class Converter:
    """Volts <-> codes of an A/D (signed codes) or D/A (unsigned codes) converter.

    Parameters
    ----------
    low, high : float
        Input or output range, V.
    bits : int
        Resolution.
    signed : bool
        A/D codes centred on zero (``-2^(bits-1) .. 2^(bits-1) - 1``), else ``0 .. 2^bits - 1``.
    """

    def __init__(self, low, high, bits, signed):
        if not high > low or not 1 <= bits <= 16:
            raise ConfigError('converter', f'range [{low:g}, {high:g}] V with {bits} bits: needs high > low '
                                           'and 1..16 bits')
        self.low, self.high, self.bits = float(low), float(high), int(bits)
        self.top = 2 ** bits - 1
        self.offset = 2 ** (bits - 1) if signed else 0
        self.lsb = (self.high - self.low) / self.top

    def to_code(self, volts):
        """Nearest code, clipped to the range."""
        count = round((volts - self.low) / self.lsb)
        count = 0 if count < 0 else self.top if count > self.top else count
        return count - self.offset

    def to_volts(self, code):
        """Volts of a code."""
        return self.low + (code + self.offset) * self.lsb


@dataclass(frozen=True)
class LinkBudget:
    """What one control period asks of a serial link (:func:`link_budget`)."""

    samples_bytes: int        # one SAMPLES frame, bytes
    command_bytes: int        # one COMMAND frame, bytes
    to_host_bytes_s: float    # device -> host, bytes/s
    to_device_bytes_s: float  # host -> device, bytes/s
    to_host_load: float       # fraction of the link's rate, device -> host (a UART is full duplex)
    to_device_load: float     # fraction of the link's rate, host -> device
    wire_s: float             # SAMPLES out plus COMMAND back on the wire, s: what the period leaves the host is
                              # the period minus this


def link_budget(channels, coils, rate_hz, baud, bits_per_byte=10):
    """The serial link's load at ``rate_hz`` for ``channels`` A/D channels and ``coils`` coils, at ``baud``
    bit/s with ``bits_per_byte`` bits on the wire per byte (8N1: 10)."""
    samples = len(encode(SAMPLES, 0, samples_payload(0, [0] * channels)))
    command = len(encode(COMMAND, 0, command_payload(0, [0] * coils)))
    bytes_s = baud / bits_per_byte
    return LinkBudget(samples_bytes=samples, command_bytes=command, to_host_bytes_s=samples * rate_hz,
                      to_device_bytes_s=command * rate_hz, to_host_load=samples * rate_hz / bytes_s,
                      to_device_load=command * rate_hz / bytes_s, wire_s=(samples + command) / bytes_s)


def _possible_length(kind, length):
    """True if a frame of type ``kind`` can have a payload of ``length`` bytes (the table above)."""
    if kind in (HELLO, START, STOP):
        return length == 0
    if kind == INFO:
        return length == _INFO.size
    if kind in (SAMPLES, COMMAND):
        return length >= 4 and (length - 4) % 2 == 0
    return False


@dataclass
class LinkStatistics:
    """What :class:`FrameDecoder` had to do to the byte stream."""

    frames: int = 0
    crc_errors: int = 0
    skipped_bytes: int = 0
    lost_frames: int = 0


class FrameDecoder:
    """Bytes in, :class:`Frame` s out; resynchronises on the sync word after any damage.

    A header whose type is unknown or whose length no frame of that type has, and a
    frame with a bad CRC, are not frames: counted as ``crc_errors``, the search for
    the sync word goes on from the next byte; bytes that do not start a frame are
    skipped (``skipped_bytes``); a forward jump in the sender's ``seq`` counts the
    frames lost in between (``lost_frames``).  A corrupted length byte of a SAMPLES
    or COMMAND frame holds the frames behind it until that many bytes (at most 262)
    have come; a CRC-16 that matches damaged bytes by chance (1 in 65536) passes.
    """

    def __init__(self):
        self.stats = LinkStatistics()
        self._buffer = bytearray()
        self._next_seq = None

    def feed(self, data):
        """Add received bytes; returns the complete frames they finish, in order."""
        buffer = self._buffer
        buffer += data
        frames = []
        while True:
            start = buffer.find(SYNC)
            if start < 0:
                keep = 1 if buffer[-1:] == SYNC[:1] else 0
                self.stats.skipped_bytes += len(buffer) - keep
                del buffer[:len(buffer) - keep]
                return frames
            if start:
                self.stats.skipped_bytes += start
                del buffer[:start]
            if len(buffer) < 2 + _HEADER.size:
                return frames
            kind, seq, length = _HEADER.unpack_from(buffer, 2)
            if not _possible_length(kind, length):
                self.stats.crc_errors += 1
                del buffer[:2]          # not a frame header: look for the next sync word
                continue
            end = 2 + _HEADER.size + length + 2
            if len(buffer) < end:
                return frames
            body = bytes(buffer[2:end - 2])
            (crc,) = struct.unpack_from('<H', buffer, end - 2)
            if crc != binascii.crc_hqx(body, 0xFFFF) or kind not in TYPE_NAMES:
                self.stats.crc_errors += 1
                del buffer[:2]          # not a frame after all: look for the next sync word
                continue
            del buffer[:end]
            gap = (seq - self._next_seq) & 0xFFFF if self._next_seq is not None else 0
            if 0 < gap < 0x8000:
                self.stats.lost_frames += gap   # a backwards jump is a repeat or a restarted sender
            self._next_seq = (seq + 1) & 0xFFFF
            self.stats.frames += 1
            frames.append(Frame(kind, seq, body[_HEADER.size:]))
