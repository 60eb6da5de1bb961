# Seed 003's working case (sec. 7.2): one point (gap_1, the "yellow" magnet) levitating under its
# lead, the other two magnets off (0 V: the allocation's coils without an effort) and their points
# resting on the supports.  Same lead as dasilva_plate_lead.
name: dasilva_plate_lead_one_point
dofs: [gap_1]
controllers:
  gap_1:
    type: lead
    design: explicit
    gain: -3000.0             # V/m = -1200 A/m / 0.4 A/V
    zero_rad_s: 49.0
    pole_rad_s: 149.0
    min_effort: 0.0
    max_effort: 5.0
allocation:
  type: direct
  max_volts: 5.0
