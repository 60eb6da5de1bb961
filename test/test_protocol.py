"""The serial protocol between the driver and the device: frames, their damage, the converters."""

from maglev_hardware import protocol as p


def test_frames_round_trip_and_damage_is_counted_not_fatal():
    frames = [p.encode(p.SAMPLES, seq, p.samples_payload(seq, [seq, -seq, 4095])) for seq in range(5)]
    stream = frames[0] + b'\x00\x13garbage' + frames[1]
    bad = bytearray(frames[2])
    bad[9] ^= 0xFF                                            # corrupted payload: CRC fails
    stream += bytes(bad) + frames[4]                          # frame 3 lost
    decoder = p.FrameDecoder()
    out = []
    for i in range(0, len(stream), 5):                        # delivered in arbitrary pieces
        out += decoder.feed(stream[i:i + 5])
    assert [f.seq for f in out] == [0, 1, 4]
    assert p.parse_samples(out[2].payload) == (4, (4, -4, 4095))
    assert decoder.stats.crc_errors == 1 and decoder.stats.lost_frames == 2 and decoder.stats.skipped_bytes >= 9
    info = p.DeviceInfo(version=p.VERSION, channels=8, coils=4, adc_bits=16, dac_bits=16, rate_hz=1000.0,
                        adc_range=(-10.0, 10.0), dac_range=(0.0, 5.0))
    assert p.parse_info(p.info_payload(info)) == info


def test_converters_quantise_and_clip():
    adc = p.Converter(-5.0, 5.0, 13, signed=True)             # seed 003's MultiQ-3 A/D
    assert adc.to_code(-5.0) == -4096 and adc.to_code(5.0) == 4095 and adc.to_code(99.0) == 4095
    assert abs(adc.to_volts(adc.to_code(1.234)) - 1.234) <= adc.lsb / 2
    dac = p.Converter(0.0, 5.0, 12, signed=False)
    assert dac.to_code(-1.0) == 0 and dac.to_code(5.0) == 4095
