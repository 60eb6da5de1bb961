# Seed 001 chapter 6 experiment with the rigid-body RLQ (heave, roll, pitch; min-max
# allocation; torsion not controlled), the case of Fig. 6.1: levitating at 5 mm, a -0.6 mm
# offset on the measured gap 4 at 2 s (the code's sign, erratum 6), sensor models on.
# The seed found it unstable: z, phi, theta held, the uncontrolled torsion grows.
name: costa_sensor_offset_rigid
rig: costa_vehicle
controllers: costa_rlq_rigid
duration_s: 6.0
control_rate_hz: 1000.0
sensors: modelled
noise_seed: 1
initial:
  heave: 5.0e-3
disturbances:
  gap_offset:
    gap_4: [{time_s: 2.0, value_m: -0.6e-3}]
metrics:
  disturbance: {signal: heave, time_s: 2.0}
  rms: {time_s: 2.0, period_s: 8.2e-3, points: 500}
