# The seed-001 vehicle with its gap sensors and accelerometers moved onto the magnets'
# lateral line (b/2 = B = 0.1575 m): what the seed's sec. 5.8 linear per-DOF models assume
# (the inverse force law fed with the gap at the magnet itself).  On the real geometry
# (sensors at b/2 = 0.2485 m) the law v = z_sensor sqrt(F/k_v) adds a roll and torsion
# stiffness of about 4 F0 B 2 (b/2 - B) / z0 = 5.5 kN m/rad, larger than the RLQ's own
# K1 (3.6 and 6.7 kN m/rad): see docs/comparison.md.
name: costa_vehicle_colocated
extends: costa_vehicle
description: seed-001 vehicle, sensors colocated with the magnets (sec. 5.8 assumption)
plant:
  sensor_lateral: 0.1575
measurement:
  sensor_lateral: 0.1575
