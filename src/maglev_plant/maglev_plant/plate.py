"""Geometry and inertia of the triangular plate of seed 003 (da Silva, Cutin, Machado 2001).

The rig is an acrylic equilateral triangle (side ``a`` = 300 mm) on a vertical
shaft that locks yaw and the horizontal translations, so the plate heaves and
tilts: coordinates ``q = [z, phi, theta]`` (heave, m, gap positive down; roll and
pitch, rad).  Frame: body axes at the centroid, x forward, y right, z down
(FRD, as the vehicle of seed 001).  A point at ``(X, Y)`` has the small-angle gap
``g = z + Y phi - X theta`` (roll right side down opens ``Y > 0``, pitch nose up
closes ``X > 0``), so the point gaps are ``g = T q`` with rows ``[1, Y, -X]``
(docs/seeds/003_dasilva_plate.md sec. 2).  The generalised forces of upward point forces are
``-T^T F`` (virtual work), so the efforts are ``[F_z, M_phi, M_theta] =
diag(1, -1, -1) T^T F`` and the decoupling allocation is their inverse.

The seed gives no point positions ("near each vertex"), no plate mass and no
inertia: the defaults (points at r = 0.15 m, 90/210/330 deg; M = 0.075 kg, three
times the 25 g the seed's 1-DOF model gives each point; a thin lamina,
``I = M a^2 / 24``) are assumptions, named in config/rigs/dasilva_plate.yaml.
"""

import math

import numpy as np

from maglev_common.validation import ConfigError, positive, vector


def point_geometry(radius, angles_deg):
    """Rows ``[1, Y_i, -X_i]`` of ``T`` for points at ``radius`` (m) and angles (deg) from the x axis."""
    radius = positive('plant.point_radius', radius, 'm')
    angles = vector('plant.point_angles_deg', angles_deg, 3, unit='deg')
    rows = tuple((1.0, radius * math.sin(math.radians(a)), -radius * math.cos(math.radians(a))) for a in angles)
    if abs(np.linalg.det(np.array(rows))) < 1e-9 * radius ** 2:
        raise ConfigError('plant.point_angles_deg', f'{list(angles)}: the three points must not be collinear')
    return rows


def lamina_inertia(mass, side):
    """Roll and pitch inertia of a thin equilateral-triangle lamina about centroidal in-plane axes,
    ``M a^2 / 24`` (kg m^2); the central slot and the laminations are ignored."""
    inertia = positive('plant.mass', mass, 'kg') * positive('plant.plate_side', side, 'm') ** 2 / 24.0
    return (inertia, inertia)


def point_mass_matrix(geometry, mass, inertias):
    """Mass matrix in point coordinates, ``T^-T diag(M, I, I) T^-1`` (kg).

    Its off-diagonal terms are the coupling the seed's three independent 1-DOF
    models ignore (docs/seeds/003_dasilva_plate.md sec. 2): it is diagonal only for points at the
    inradius ``r^2 = 2 I / M``.  A diagonal term is the mass a point sees when it
    alone lifts and the other two rest on their supports (the kinetic energy of
    that motion is ``0.5 M_ii g_i'^2``).
    """
    t_inv = np.linalg.inv(np.array(geometry, dtype=float))
    return t_inv.T @ np.diag([mass, *inertias]) @ t_inv


def modal_masses(geometry, mass, inertias):
    """Eigenvalues of :func:`point_mass_matrix`, ascending (kg): the mass each mode of three identical
    point loops sees (heave ``M/3``; the two tilt modes ``2 I / (3 r^2)`` for symmetric points)."""
    return tuple(float(m) for m in np.linalg.eigvalsh(point_mass_matrix(geometry, mass, inertias)))

