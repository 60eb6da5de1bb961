# Seed 001's vehicle on the wall clock, for the hardware path (maglev run --realtime, maglev hil):
# levitating at 5 mm with the sensor models, a heave step to 5.5 mm at 1.5 s, at 500 Hz with
# next_tick actuation (each command acts one period after its sample; the seed ran 5 kHz on its DSP).
# At 250 Hz the delay-augmented design does not hold the vehicle with the sensor models (the
# accelerometers' filtered velocity lags beyond what the DOF model includes: docs/hardware.md).
# Controllers: costa_rlq_nonrigid (designed for the rate and the one-period delay at start-up).
name: costa_realtime
rig: costa_vehicle
controllers: costa_rlq_nonrigid
duration_s: 4.0
control_rate_hz: 500.0
actuation: next_tick
sensors: modelled
noise_seed: 1
initial:
  heave: 5.0e-3
references:
  heave: [{time_s: 1.5, value: 5.5e-3}]
metrics:
  reference_step: {signal: heave, time_s: 1.5}
