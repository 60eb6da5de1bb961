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


def test_the_vehicle_at_the_seeds_5_khz_fits_a_2_mbaud_uart_in_bytes_not_in_time():
    """docs/firmware.md's link budget: 8 channels and 4 coils at 5 kHz are 28 + 20 bytes a period,
    140 and 100 kB/s; a 2 Mbit/s 8N1 UART carries them (70 % and 50 %, full duplex), but the two frames
    take 240 us on the wire, more than the 200 us period the next-tick contract gives a command."""
    budget = p.link_budget(channels=8, coils=4, rate_hz=5000.0, baud=2_000_000)
    assert (budget.samples_bytes, budget.command_bytes) == (28, 20)
    assert budget.to_host_bytes_s == 140_000 and budget.to_device_bytes_s == 100_000
    assert abs(budget.to_host_load - 0.70) < 1e-9 and abs(budget.to_device_load - 0.50) < 1e-9
    assert abs(budget.wire_s - 240e-6) < 1e-12 and budget.wire_s > 1 / 5000.0
    assert p.link_budget(channels=8, coils=4, rate_hz=5000.0, baud=921_600).to_host_load > 1.0
