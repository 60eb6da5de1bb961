# The decoupled fix on seed 003's plate: heave, roll and pitch leads behind F = T^-T [F_z, M_phi,
# M_theta], all three magnets on.  Levitating at x0 = 18.5 mm; heave reference 18.5 -> 18.3 mm at
# 0.5 s, a 2 mrad roll step at 2 s, a 0.5 g load at the centroid at 3.5 s (the leads have no
# integrator: the plate settles ~0.15 mm lower; seed 003 never got its outer PI loop to work).
# Controllers: dasilva_plate_decoupled.
name: dasilva_plate_decoupled
rig: dasilva_plate
controllers: dasilva_plate_decoupled
duration_s: 5.0
control_rate_hz: 1000.0
sensors: modelled
noise_seed: 1
references:
  heave: [{time_s: 0.5, value: 0.0183}]
  roll: [{time_s: 2.0, value: 0.002}]
disturbances:
  added_mass: [{time_s: 3.5, value_kg: 0.0005}]
metrics:
  reference_step: {signal: heave, time_s: 0.5, until_s: 2.0}
  disturbance: {signal: heave, time_s: 3.5}
