# Seed 000's Appendix B parameter set (likely PEGUEROS et al. 2017's values): a physically
# plausible beam (J ~ m (2l)^2 / 12), an oscillating plant with poles -16.6, +-102.5j rad/s.
# None of the seed's reported results use it.
name: rabelo_beam_appendix
extends: rabelo_beam
description: pivoted beam, seed 000 Appendix B parameter set
plant:
  mass: 0.595
  magnet_arm: 0.2
  cm_offset: 0.009
  inertia: 0.01
  force_constant: 1.1252e-6
  coil_resistance: 4.5
  coil_inductance: 0.2703
  gravity: 9.8
