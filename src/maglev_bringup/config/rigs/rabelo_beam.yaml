# Pivoted beam of seed 000 (I. A. Rabelo, UnB/FGA 2022; docs/rigs.md):
# one coil acting on a NdFeB magnet at the beam end, an Allegro A1308 linear Hall sensor.
# Table 6 parameters, as the seed's results use them (J = 0.967 kg m^2 is implausible for a
# 0.15 kg beam; the appendix parameter set is config/rigs/rabelo_beam_appendix.yaml).
name: rabelo_beam
kind: pivoted_beam
description: pivoted beam, one coil, A1308 Hall sensor (seed 000, Table 6)
plant:
  mass: 0.15
  magnet_arm: 0.23
  cm_offset: 0.014
  inertia: 0.967
  force_constant: 3.0e-7
  coil_resistance: 1.6
  coil_inductance: 0.96e-3
  gravity: 9.81
  initial_position: [0.001]   # the seed's linearisation point
  min_angle: -0.029           # the magnet reaches the surface (sec. 7.2)
  max_angle: 0.1              # assumed upper stop
position_sensors:             # Table 5 calibration (the seed's default), 5 V supply, 10-bit A/D (assumed)
  channel_ids: [hall_1]
  coil_crosstalk: 0.0         # V/A: the coil field seen by the sensor, not quantified by the seed
  noise_volts: 0.001
  supply_volts: 5.0
  adc_bits: 10
