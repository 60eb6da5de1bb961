# Seed 003 as built: one lead per plate point, K (s + 49)/(s + 149) Tustin at h = 1 ms (eqs. 6.3,
# 6.11), each on its own point's gap, each commanding its own driver (no coupling between the loops).
# K: the seed's tuned gains are not given ("much smaller" than calculated, in its V/V units).
# K = -1200 A/m is a gain at which one point alone levitates with margin on this rig (test): a
# designer working from the seed's identified 105 rad/s pole (sec. 7.1) needs |K| > 674 A/m.
# Effort = driver command, V: bias (the equilibrium command) + (K / 0.4 A/V) lead(e).
name: dasilva_plate_lead
dofs: [gap_1, gap_2, gap_3]
controllers:
  gap_1: &point
    type: lead
    design: explicit
    gain: -3000.0             # V/m = K / driver gain = -1200 A/m / 0.4 A/V
    zero_rad_s: 49.0
    pole_rad_s: 149.0
    min_effort: 0.0           # the driver's 0..5 V input
    max_effort: 5.0
  gap_2: *point
  gap_3: *point
allocation:
  type: direct
  max_volts: 5.0
