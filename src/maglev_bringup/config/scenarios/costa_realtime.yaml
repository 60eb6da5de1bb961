# Seed 001's vehicle on the wall clock, for the hardware path (maglev run --realtime, maglev hil):
# levitating at 5 mm with the sensor models, a heave step to 5.5 mm at 1.5 s, at 250 Hz (a rate the
# Python graph holds in real time on two cores; the seed ran 5 kHz on its DSP).
# Controllers: costa_rlq_nonrigid (designed for the rate at start-up).
name: costa_realtime
rig: costa_vehicle
controllers: costa_rlq_nonrigid
duration_s: 4.0
control_rate_hz: 250.0
sensors: modelled
noise_seed: 1
initial:
  heave: 5.0e-3
references:
  heave: [{time_s: 1.5, value: 5.5e-3}]
metrics:
  reference_step: {signal: heave, time_s: 1.5}
