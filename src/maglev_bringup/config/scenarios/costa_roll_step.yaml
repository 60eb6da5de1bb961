# Seed 001 sec. 5.8, roll case: levitating at 5 mm with roll = -0.008 rad, roll reference
# step to 0 at 2 s, a 25 N m roll torque at 3 s.  Non-rigid RLQ set, ideal sensors, 5 kHz,
# sensors on the magnets as the seed's linear models (config/rigs/costa_vehicle_colocated.yaml).
# Seed figures: t_r 0.092 s, t_s 0.47 s, M_p 39.5 %, d_e 0.0058 rad.
name: costa_roll_step
rig: costa_vehicle_colocated
controllers: costa_rlq_nonrigid
duration_s: 5.0
control_rate_hz: 5000.0
sensors: ideal
noise_seed: 1
initial:
  heave: 5.0e-3
  roll: -0.008
references:
  roll: [{time_s: 2.0, value: 0.0}]
disturbances:
  torque:
    roll: [{time_s: 3.0, value: 25.0}]
metrics:
  reference_step: {signal: roll, time_s: 2.0, until_s: 3.0}
  disturbance: {signal: roll, time_s: 3.0}
