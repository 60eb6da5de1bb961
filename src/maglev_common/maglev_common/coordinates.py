"""Names of the coordinates and channels the rigs share (REP 103 body frame, FRD as in seed 001).

The seed-001 vehicle's rigid-body coordinates are heave (m, down +), roll, pitch
(rad) and torsion (rad, the twist between front and rear bogies); its four
corner gaps (m, opening +) and four accelerometers (m/s^2, down +) are numbered
front-left, front-right, rear-right, rear-left.  The other rigs use subsets
(the plate: heave, roll, pitch and three point gaps; the ball: heave; the beam:
pitch).
"""

#: The vehicle's coordinates, in the order of every vector over them.
VEHICLE_DOFS = ('heave', 'roll', 'pitch', 'torsion')
#: The gap at each corner magnet (sensor), in the order of every vector over them.
CORNER_GAPS = ('gap_1', 'gap_2', 'gap_3', 'gap_4')
#: The accelerometer at each corner.
CORNER_ACCELS = ('accel_1', 'accel_2', 'accel_3', 'accel_4')
