# An identification experiment for the seed-001 vehicle: levitating at 5 mm, small steps in each
# coordinate in turn (heave +0.25 mm, roll, pitch and torsion 1 mrad), non-rigid RLQ, sensor models
# on, 500 Hz with the one-period delay (as costa_realtime: it runs on the wall clock through the
# emulated device too).  The steps excite what `maglev identify` fits: the mass and the magnets
# (heave, roll, pitch), the torsional stiffness and damping (torsion), the sensors (all).
name: costa_identification
rig: costa_vehicle
controllers: costa_rlq_nonrigid
duration_s: 5.0
control_rate_hz: 500.0
actuation: next_tick
sensors: modelled
noise_seed: 1
initial:
  heave: 5.0e-3
references:
  heave: [{time_s: 1.0, value: 5.25e-3}]
  roll: [{time_s: 2.0, value: 1.0e-3}]
  pitch: [{time_s: 3.0, value: 1.0e-3}]
  torsion: [{time_s: 4.0, value: 1.0e-3}]
metrics:
  reference_step: {signal: heave, time_s: 1.0, until_s: 2.0}
