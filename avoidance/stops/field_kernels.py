"""The verified stop's clearance side, compiled: points, obstacles' fields and chord bounds.

Used by :mod:`~avoidance.stops.clearance` (and :mod:`~avoidance.stops.verifier` for the
points blended from frames); the torque side's kernels are in :mod:`~avoidance.stops.kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from avoidance.stops.kernels import robust, stage_bounds
from avoidance.stops.levers import curvature_bound

__all__ = [
    "body_points",
    "box_clearances",
    "chord_clearance",
    "wall_clearances",
    "wall_stop_clearance",
]


@njit(cache=True, nogil=True)
def body_points(R, t, owner, local, out):
    """Points fixed to joints in world axes: ``out[k] = R[owner[k]] local[k] + t[owner[k]]``.

    ``R`` (j, 3, 3), ``t`` (j, 3): the joints' placements; ``local`` (m, 3); ``out`` (m, 3).
    """
    for k in range(local.shape[0]):
        j = owner[k]
        for a in range(3):
            out[k, a] = (
                R[j, a, 0] * local[k, 0] + R[j, a, 1] * local[k, 1] + R[j, a, 2] * local[k, 2]
            ) + t[j, a]


@njit(cache=True, nogil=True)
def box_clearances(P, columns, centers, rotations, halves, radii, out, G):
    """Clearances (m) of every point to still boxes at every sample, into their columns.

    The signed distance to the box less the point's radius: ``P`` (K, m, 3); box ``b`` (its
    centre ``centers[b]``, body axes ``rotations[b]`` in world axes, ``halves[b]``) into
    ``out[:, :, columns[b]]``; ``radii`` (m,); its gradient in world axes into ``G`` (K, m,
    o, 3) (outside: from the box's nearest point; inside: the nearest face's normal).
    """
    K, mp, _ = P.shape
    x, grad = np.empty(3), np.empty(3)
    for b in range(columns.shape[0]):
        c, R, e, col = centers[b], rotations[b], halves[b], columns[b]
        for j in range(K):
            for k in range(mp):
                outside, inside, face = 0.0, -math.inf, 0
                for a in range(3):
                    x[a] = (
                        (P[j, k, 0] - c[0]) * R[0, a]
                        + (P[j, k, 1] - c[1]) * R[1, a]
                        + (P[j, k, 2] - c[2]) * R[2, a]
                    )
                    q = abs(x[a]) - e[a]
                    if q > inside:
                        inside, face = q, a
                    grad[a] = math.copysign(q, x[a]) if q > 0.0 else 0.0
                    if q > 0.0:
                        outside += q * q
                if outside > 0.0:
                    d = math.sqrt(outside)
                    for a in range(3):
                        grad[a] /= d
                else:
                    d = inside
                    for a in range(3):
                        grad[a] = 0.0
                    grad[face] = 1.0 if x[face] >= 0.0 else -1.0
                out[j, k, col] = d - radii[k]
                for w in range(3):
                    G[j, k, col, w] = R[w, 0] * grad[0] + R[w, 1] * grad[1] + R[w, 2] * grad[2]


@njit(cache=True, nogil=True)
def wall_clearances(P, normals, offsets, out):
    """Clearances (m) of every point to every still wall at every sample, into ``out``.

    ``P`` (K, m, 3); ``normals`` (o, 3); ``offsets`` (m, o): each wall's offset plus the
    point's radius; ``out`` (K, m, o).
    """
    K, mp, _ = P.shape
    no = normals.shape[0]
    for j in range(K):
        for k in range(mp):
            for o in range(no):
                out[j, k, o] = (
                    P[j, k, 0] * normals[o, 0]
                    + P[j, k, 1] * normals[o, 1]
                    + P[j, k, 2] * normals[o, 2]
                    - offsets[k, o]
                )


@njit(cache=True, nogil=True)
def chord_clearance(s, P, D, G, linear, R, starts, vel, acc, moved, D0, error, out):
    """Each interval's lowest clearance (m) by the chord bound, into ``out`` (K - 1,).

    ``s`` (K,): the samples' path parameters; ``P`` (K, m, 3) the points' positions; ``D``
    (K, m, o) their clearances; ``G`` (K, m, o, 3) their gradients in the position, or an
    empty array; ``linear`` (o,): 1 for an obstacle whose distance is affine in the position
    (a still wall: the chord's lowest is at an end), 0 for one only 1-Lipschitz (the lowest is
    at least ``(d_a + d_b - |p_b - p_a|) / 2``); ``R`` (m, nv) the points' levers; ``starts``,
    ``vel``, ``acc``: the path's stages; ``moved`` (K - 1, o) how much each obstacle's distance
    to a fixed point changes over each interval (0 for a still one); ``D0`` (m, o): each
    pair's clearance where the stop starts; ``error``: the model error a pair's approach is
    lengthened by (:func:`robust`). Each interval's bound takes the point's curve off its
    chord by ``h^2 |p''| / 8``.

    A still obstacle's signed distance is convex (every obstacle is a convex set), so the
    supporting plane at either end bounds it from below along the chord:
    ``d(u) >= max(d_a + u g_a.dp, d_b - (1 - u) g_b.dp)`` (:func:`_planes_low`), far tighter
    than the Lipschitz bound where the points slide along a face.
    """
    K, mp, no = D.shape
    n = R.shape[1]
    planes = G.shape[0] == K
    qd, qdd = np.empty(n), np.empty(n)
    dp = np.empty(3)
    for j in range(K - 1):
        h = s[j + 1] - s[j]
        stage_bounds(starts, vel, acc, s[j], s[j + 1], qd, qdd)
        low = math.inf
        for k in range(mp):
            sag = h * h * curvature_bound(R[k], qd, qdd) / 8.0
            chord = 0.0
            for x in range(3):
                dp[x] = P[j + 1, k, x] - P[j, k, x]
                chord += dp[x] ** 2
            chord = math.sqrt(chord)
            for o in range(no):
                da, db = D[j, k, o], D[j + 1, k, o]
                if linear[o] and moved[j, o] == 0.0:
                    value = min(da, db)
                else:
                    value = 0.5 * (da + db - chord - moved[j, o])
                    if planes and moved[j, o] == 0.0:
                        value = max(value, _planes_low(da, db, G[j, k, o], G[j + 1, k, o], dp))
                low = min(low, robust(value - sag, D0[k, o], error))
        out[j] = low


@njit(cache=True, nogil=True)
def _planes_low(da, db, ga, gb, dp):
    """The lowest over ``u`` in [0, 1] of ``max(da + u alpha, db - (1 - u) beta)``.

    ``alpha = ga.dp``, ``beta = gb.dp``: the supporting planes at the chord's ends, each a lower
    bound of a convex distance along it; their maximum is lowest at an end or where they cross.
    """
    alpha = ga[0] * dp[0] + ga[1] * dp[1] + ga[2] * dp[2]
    beta = gb[0] * dp[0] + gb[1] * dp[1] + gb[2] * dp[2]
    low = min(max(da, db - beta), max(da + alpha, db))
    if alpha != beta:
        u = (db - beta - da) / (alpha - beta)
        if 0.0 < u < 1.0:
            low = min(low, da + u * alpha)
    return low


@njit(cache=True, nogil=True)
def wall_stop_clearance(s, P, normals, offsets, R, starts, vel, acc, origin, D0, error, bounds):
    """Still walls: the samples' lowest clearance (m), each interval's bound into ``bounds``.

    ``s`` (K,) from the origin, ``P`` (K, m, 3), ``normals`` (o, 3), ``offsets`` (m, o): each
    wall's offset plus the point's radius; ``R`` (m, nv) the points' levers; the path's stages;
    ``D0`` (m, o): each pair's clearance where the stop starts, and ``error`` the model error
    (:func:`robust`); ``bounds`` (K - 1,): each interval's lowest clearance by the chord bound.
    """
    K, mp, _ = P.shape
    no, n = normals.shape[0], R.shape[1]
    qd, qdd = np.empty(n), np.empty(n)
    D = np.empty((K, mp, no))
    wall_clearances(P, normals, offsets, D)
    low = math.inf
    for j in range(K):
        for k in range(mp):
            for o in range(no):
                low = min(low, robust(D[j, k, o], D0[k, o], error))
    for j in range(K - 1):
        h = s[j + 1] - s[j]
        stage_bounds(starts, vel, acc, s[j] + origin, s[j + 1] + origin, qd, qdd)
        b = math.inf
        for k in range(mp):
            sag = h * h * curvature_bound(R[k], qd, qdd) / 8.0
            for o in range(no):
                b = min(b, robust(min(D[j, k, o], D[j + 1, k, o]) - sag, D0[k, o], error))
        bounds[j] = b
    return low
