# Seed 001 sec. 5.8, pitch case: levitating at 5 mm with pitch = -0.008 rad, pitch reference
# step to 0 at 2 s, a 25 N m pitch torque at 3 s.  Non-rigid RLQ set, ideal sensors, 5 kHz.
# Seed figures: t_r 0.091 s, t_s 0.46 s, M_p 39.5 %, d_e 0.0042 rad.
name: costa_pitch_step
rig: costa_vehicle
controllers: costa_rlq_nonrigid
duration_s: 5.0
control_rate_hz: 5000.0
sensors: ideal
noise_seed: 1
initial:
  heave: 5.0e-3
  pitch: -0.008
references:
  pitch: [{time_s: 2.0, value: 0.0}]
disturbances:
  torque:
    pitch: [{time_s: 3.0, value: 25.0}]
metrics:
  reference_step: {signal: pitch, time_s: 2.0, until_s: 3.0}
  disturbance: {signal: pitch, time_s: 3.0}
