# Seed 001 sec. 5.8, heave case (5.49): levitating in equilibrium at 7.5 mm, heave
# reference step to 5.0 mm at 2 s, +10 kg load at 3 s.  Ideal sensors, as in the
# seed's simulation (exact positions and velocities).
# Seed figures: t_r 0.092 s, t_s 0.48 s, M_p 39.6 %, d_e 1.4 mm, t_p < 0.7 s.
name: costa_heave_step
rig: costa_vehicle
controllers: costa_rlq_nonrigid
duration_s: 5.0
control_rate_hz: 5000.0   # the seed's rate: at 1 kHz the sampled accelerometer velocity lags (docs/design.md)
sensors: ideal
noise_seed: 1
initial:
  heave: 7.5e-3
references:
  heave: [{time_s: 2.0, value: 5.0e-3}]
disturbances:
  added_mass: [{time_s: 3.0, value_kg: 10.0}]
metrics:
  reference_step: {signal: heave, time_s: 2.0, until_s: 3.0}
  disturbance: {signal: heave, time_s: 3.0}
