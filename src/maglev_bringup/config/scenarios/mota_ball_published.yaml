# Seed 002 case 4 on the nonlinear plant (eq. 10): levitating in equilibrium at 12 mm, steps of
# the reference to 13 mm at 1 s and to 11 mm at 3 s, a 4 g load at 5 s; barrier sensor model,
# T = 0.01 s.  Controllers: mota_ball_published.
name: mota_ball_published
rig: mota_ball
controllers: mota_ball_published
duration_s: 7.0
control_rate_hz: 100.0
actuation: on_arrival     # the seed's own loop timing, so that the law runs its published gains (eqs. 22-24)
sensors: modelled
noise_seed: 1
initial:
  heave: 0.012
references:
  heave: [{time_s: 1.0, value: 0.013}, {time_s: 3.0, value: 0.011}]
disturbances:
  added_mass: [{time_s: 5.0, value_kg: 0.004}]
metrics:
  reference_step: {signal: heave, time_s: 1.0, until_s: 3.0}
  disturbance: {signal: heave, time_s: 5.0}
