# Seed 001 sec. 5.8, torsion case: levitating at 5 mm with torsion = -0.008 rad, torsion reference
# step to 0 at 2 s, a 25 N m torsion torque at 3 s.  Non-rigid RLQ set, ideal sensors, 5 kHz,
# sensors on the magnets as the seed's linear models (config/rigs/costa_vehicle_colocated.yaml).
# Seed figures: t_r 0.068 s, t_s 0.34 s, M_p 38.9 %, d_e 0.0031 rad.
name: costa_torsion_step
rig: costa_vehicle_colocated
controllers: costa_rlq_nonrigid
duration_s: 5.0
control_rate_hz: 5000.0
sensors: ideal
noise_seed: 1
initial:
  heave: 5.0e-3
  torsion: -0.008
references:
  torsion: [{time_s: 2.0, value: 0.0}]
disturbances:
  torque:
    torsion: [{time_s: 3.0, value: 25.0}]
metrics:
  reference_step: {signal: torsion, time_s: 2.0, until_s: 3.0}
  disturbance: {signal: torsion, time_s: 3.0}
