# Seed 001 chapter 6 experiment: levitating at 5 mm, a 0.6 mm step offset on the
# measured gap 4 at 2 s, non-rigid RLQ, sensor models on (noise, clipping,
# quantisation, accelerometer reference averaging, high-pass + integrator velocity).
# The text says +0.6 mm; the Pascal code that produced Table 6.1 subtracts it
# (erratum 6): the code's sign is used.  RMS as Table 6.1: 500 points every 8.2 ms
# after the perturbation (the run ends at 6 s, so 488 of them exist).
name: costa_sensor_offset
rig: costa_vehicle
controllers: costa_rlq_nonrigid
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
