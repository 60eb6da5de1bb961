# Seed 003: the three independent point leads the seed built (unstable together, sec. 7.2)
# against the decoupled heave/roll/pitch leads it names as the fix, all three magnets on, under
# the same small load.  The seed's figure: three point loops together did not levitate.
name: dasilva_plate_point_leads_vs_decoupled
description: Seed 003 plate, three point leads (K = -1200 A/m) vs decoupled heave/roll/pitch leads
scenario: dasilva_plate_load
runs:
  - label: three point leads (as built)
    controllers: dasilva_plate_lead
    seed: {stable: false}
  - label: decoupled (the fix)
    controllers: dasilva_plate_decoupled
