# Seed 003's plate with all three magnets on, levitating at x0 = 18.5 mm, a 0.5 g load at the
# centroid at 1 s: no reference step, so every controller set of the plate's three points runs it
# (the experiment dasilva_plate_point_leads_vs_decoupled).  Controllers: dasilva_plate_decoupled.
name: dasilva_plate_load
rig: dasilva_plate
controllers: dasilva_plate_decoupled
duration_s: 3.0
control_rate_hz: 1000.0
sensors: modelled
noise_seed: 1
disturbances:
  added_mass: [{time_s: 1.0, value_kg: 0.0005}]
metrics:
  disturbance: {signal: heave, time_s: 1.0}
  rms: {time_s: 1.0, period_s: 1.0e-3, points: 2000}
