# Seed 003's working case (sec. 7.2): point 1 levitating alone at 18.5 mm, the other two magnets off
# and their points resting on the supports at 20 mm (so the plate starts tilted: heave 19.5 mm,
# roll (2 g1 - g2 - g3)/(3 r) = -6.667 mrad, started 6 um clear of them); a 0.2 mm step of the reference at 0.5 s.
# Controllers: dasilva_plate_lead_one_point.
name: dasilva_plate_one_point
rig: dasilva_plate
controllers: dasilva_plate_lead_one_point
duration_s: 3.0
control_rate_hz: 1000.0
sensors: modelled
noise_seed: 1
initial:
  heave: 0.0195
  roll: -0.00666            # a hair inside the supports
references:
  gap_1: [{time_s: 0.5, value: 0.0187}]
metrics:
  reference_step: {signal: gap_1, time_s: 0.5}
