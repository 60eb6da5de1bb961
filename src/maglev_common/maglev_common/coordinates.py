"""Names of the coordinates and channels the rigs share (REP 103 body frame, FRD as in seed 001),
and the vehicle's corner geometry (:func:`four_corner_geometry`).

The seed-001 vehicle's rigid-body coordinates are heave (m, down +), roll, pitch
(rad) and torsion (rad, the twist between front and rear bogies); its four
corner gaps (m, opening +) and four accelerometers (m/s^2, down +) are numbered
front-left, front-right, rear-right, rear-left.  The other rigs use subsets
(the plate: heave, roll, pitch and three point gaps; the ball: heave; the beam:
pitch).
"""

from .validation import ConfigError

#: The vehicle's coordinates, in the order of every vector over them.
VEHICLE_DOFS = ('heave', 'roll', 'pitch', 'torsion')
#: The gap at each corner magnet (sensor), in the order of every vector over them.
CORNER_GAPS = ('gap_1', 'gap_2', 'gap_3', 'gap_4')
#: The accelerometer at each corner.
CORNER_ACCELS = ('accel_1', 'accel_2', 'accel_3', 'accel_4')


def four_corner_geometry(lateral, longitudinal, dofs=VEHICLE_DOFS):
    """Corner rows of ``G`` (or ``S``) for the four-corner EMS vehicle of seed 001.

    Corner sign table (docs/seeds/001_costa_vehicle.md sec. 1, from eqs. 3.13/3.14/3.38 and 3.45/3.48/3.52)::

        corner  roll  pitch  torsion
          1      -1    +1     -1
          2      -1    -1     +1
          3      +1    -1     -1
          4      +1    +1     +1

    Parameters
    ----------
    lateral : float
        Half-spacing across the vehicle, m (magnets: B = 0.1575; sensors: b/2).
    longitudinal : float
        Half-spacing along the vehicle, m (magnets: L = 0.2565; sensors: l/2).
    dofs : sequence of str
        Which coordinates the body has (``torsion`` may be omitted).
    """
    signs = {'roll': (-1, -1, 1, 1), 'pitch': (1, -1, -1, 1), 'torsion': (-1, 1, -1, 1)}
    arm = {'roll': lateral, 'pitch': longitudinal, 'torsion': lateral}
    rows = []
    for corner in range(4):
        row = [1.0]
        for dof in dofs[1:]:
            if dof not in signs:
                raise ConfigError('plant.dof_names', f'{dof!r} is not one of roll, pitch, torsion')
            row.append(signs[dof][corner] * arm[dof])
        rows.append(tuple(row))
    return tuple(rows)
