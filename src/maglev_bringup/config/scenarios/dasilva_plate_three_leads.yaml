# Seed 003's failure (sec. 7.2): the three independent point leads on together.  The plate starts
# levitating at x0 = 18.5 mm; a 0.2 mm step of point 1's reference at 0.5 s.  Expected (and tested):
# the plate loses levitation, the tilt modes diverge (the loop of one point is stable alone:
# dasilva_plate_one_point).  Controllers: dasilva_plate_lead.
name: dasilva_plate_three_leads
rig: dasilva_plate
controllers: dasilva_plate_lead
duration_s: 3.0
control_rate_hz: 1000.0
sensors: modelled
noise_seed: 1
references:
  gap_1: [{time_s: 0.5, value: 0.0187}]
metrics:
  reference_step: {signal: gap_1, time_s: 0.5}
