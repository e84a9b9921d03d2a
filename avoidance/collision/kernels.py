"""The collision pairs' rows from their witness points, compiled by numba."""

from __future__ import annotations

import numpy as np
from numba import njit

from avoidance.terms.formulas import material_point

__all__ = ["witness_rows"]


@njit(cache=True, nogil=True)
def witness_rows(J6, dJ6, v, normals, points, support, velocity, acceleration, rows, d_dot, d_ddot):
    """Each pair's row ``-n . (J_a - J_b)`` (m/rad), ``d_dot`` (m/s), ``d_ddot0`` (m/s^2).

    ``J6``, ``dJ6``: Pinocchio's world joint Jacobian and its time variation (6, nv) (at the
    world origin, linear then angular); ``v`` (nv,); per pair ``p``: ``normals[p]`` (3,) from
    ``a`` to ``b``, the witness points ``points[p]`` (2, 3) (m, world), ``support[p, s, c]``
    whether column ``c`` moves side ``s``'s point, ``velocity[p]`` and ``acceleration[p]`` the
    obstacle's at ``b`` (used where side ``b`` has no column); each robot side's point through
    :func:`~avoidance.terms.formulas.material_point`.
    """
    n_pairs, n = normals.shape[0], v.shape[0]
    J = np.empty((3, n))  # one side's point Jacobian, reused
    for p in range(n_pairs):
        nx, ny, nz = normals[p, 0], normals[p, 1], normals[p, 2]
        rate = 0.0
        bias = 0.0
        for c in range(n):
            rows[p, c] = 0.0
        for side in range(2):
            sign = -1.0 if side == 0 else 1.0
            moved = False
            for c in range(n):
                moved = moved or support[p, side, c]
            if moved:
                x, y, z = points[p, side, 0], points[p, side, 1], points[p, side, 2]
                vx, vy, vz, Bx, By, Bz = material_point(J6, dJ6, v, x, y, z, support[p, side], J)
                for c in range(n):
                    rows[p, c] += sign * (nx * J[0, c] + ny * J[1, c] + nz * J[2, c])
            elif side == 1:  # an obstacle's witness: its own motion
                vx, vy, vz = velocity[p, 0], velocity[p, 1], velocity[p, 2]
                Bx, By, Bz = acceleration[p, 0], acceleration[p, 1], acceleration[p, 2]
            else:
                vx = vy = vz = Bx = By = Bz = 0.0
            rate += sign * (nx * vx + ny * vy + nz * vz)
            bias += sign * (nx * Bx + ny * By + nz * Bz)
        d_dot[p] = rate
        d_ddot[p] = bias
