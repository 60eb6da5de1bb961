# Seed 001 sec. 5.8, SISO case (5.53): a corner under its SISO RLQ, 2.5 mm reference step
# then 2.5 kg.  Here all four corners at once (7.5 -> 5.0 mm at 2 s) and 10 kg at the
# centre at 3 s: by symmetry each corner is the seed's corner case (M/4, 2.5 kg).
# Ideal sensors, 5 kHz.  Seed figures: t_r 0.090 s, t_s 0.46 s, M_p 39.4 %, d_e 1.4 mm
# (the re-simulation of docs/seeds/001_costa_vehicle.md sec. 10.2: 1.32 mm).
name: costa_siso_step
rig: costa_vehicle
controllers: costa_rlq_siso
duration_s: 5.0
control_rate_hz: 5000.0
sensors: ideal
noise_seed: 1
initial:
  heave: 7.5e-3
references:
  gap_1: [{time_s: 2.0, value: 5.0e-3}]
  gap_2: [{time_s: 2.0, value: 5.0e-3}]
  gap_3: [{time_s: 2.0, value: 5.0e-3}]
  gap_4: [{time_s: 2.0, value: 5.0e-3}]
disturbances:
  added_mass: [{time_s: 3.0, value_kg: 10.0}]
metrics:
  reference_step: {signal: gap_1, time_s: 2.0, until_s: 3.0}
  disturbance: {signal: gap_1, time_s: 3.0}
