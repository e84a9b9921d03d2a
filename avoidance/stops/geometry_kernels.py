"""The compiled side of :mod:`~avoidance.stops.geometry_clearance`: rates, travels, planes."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from avoidance.stops.levers import curvature_bound

__all__ = ["body_sags", "interval_travels", "plane_bounds"]


@njit(cache=True, nogil=True)
def _rates(starts, vel, acc, sa, sb, qd, qdd):
    """Bounds on ``|q'|`` and ``|q''|`` over ``[sa, sb]`` (absolute) of a path's stages.

    ``|v_k| + u |a_k|`` on each stage ``k`` met, ``u`` how far into it: ``acc`` may be a bound
    on the magnitude (a rollout's steps).
    """
    S = starts.shape[0]
    for i in range(qd.shape[0]):
        qd[i], qdd[i] = 0.0, 0.0
    for k in range(S):
        lo = starts[k]
        hi = starts[k + 1] if k + 1 < S else math.inf
        if hi < sa or lo > sb:
            continue
        u = max(min(sb, hi) - lo, 0.0)
        for i in range(qd.shape[0]):
            qd[i] = max(qd[i], abs(vel[k, i]) + u * abs(acc[k, i]))
            qdd[i] = max(qdd[i], abs(acc[k, i]))


@njit(cache=True, nogil=True)
def interval_travels(starts, vel, acc, s, R, out):
    """How far each body can move over each interval of the samples ``s`` (m), into ``out``.

    ``starts``, ``vel``, ``acc``: the path's stages (:class:`~avoidance.stops.JointPath`; ``acc``
    a bound on the magnitude for a rollout's steps); ``s`` (K,): absolute path parameters;
    ``R`` (P, nv): the pairs' levers; ``out`` (K - 1, P). A joint's rate over an interval is at
    most ``|v_k| + u |a_k|`` on each stage ``k`` it meets, ``u`` how far into the stage.
    """
    n = vel.shape[1]
    qd, qdd = np.empty(n), np.empty(n)
    for j in range(s.shape[0] - 1):
        _rates(starts, vel, acc, s[j], s[j + 1], qd, qdd)
        h = s[j + 1] - s[j]
        for p in range(R.shape[0]):
            rate = 0.0
            for i in range(n):
                rate += R[p, i] * qd[i]
            out[j, p] = h * rate


@njit(cache=True, nogil=True)
def body_sags(starts, vel, acc, sa, sb, R, out):
    """Each body's points' largest sag off their chords over ``[sa, sb]`` (m), into ``out``.

    ``h^2 |x''| / 8`` with ``|x''|`` from the bodies' levers ``R`` (G, nv)
    (:func:`~avoidance.stops.levers.curvature_bound`).
    """
    n = vel.shape[1]
    qd, qdd = np.empty(n), np.empty(n)
    _rates(starts, vel, acc, sa, sb, qd, qdd)
    h = sb - sa
    for g in range(R.shape[0]):
        out[g] = 0.125 * h * h * curvature_bound(R[g], qd, qdd)


@njit(cache=True, nogil=True)
def plane_bounds(Xa, Xb, first, second, normals, other_low, extra, out):
    """Each pair's lowest signed distance over an interval, through two separating planes (m).

    ``Xa``, ``Xb`` (V, 3): the bodies' points at the interval's ends; ``first`` (P, 2): the
    first body's rows of them, ``second`` (P, 2) the other's (``-1``: an obstacle, whose side
    is ``other_low``); ``normals`` (P, 2, 3): each pair's planes (from the first body toward
    the other); ``other_low`` (P, 2): an obstacle's lowest ``n . y`` over the interval for each
    plane; ``extra`` (P,): the radii, sags and shifts taken off. ``out`` (P,): the better
    plane's ``min_B n . y - max_A n . x`` with the chords' ends, less ``extra``.
    """
    for p in range(first.shape[0]):
        best = -math.inf
        for c in range(2):
            n0, n1, n2 = normals[p, c, 0], normals[p, c, 1], normals[p, c, 2]
            upper = -math.inf
            for v in range(first[p, 0], first[p, 1]):
                a = n0 * Xa[v, 0] + n1 * Xa[v, 1] + n2 * Xa[v, 2]
                b = n0 * Xb[v, 0] + n1 * Xb[v, 1] + n2 * Xb[v, 2]
                upper = max(upper, a, b)
            lower = other_low[p, c]
            if second[p, 0] >= 0:
                lower = math.inf
                for v in range(second[p, 0], second[p, 1]):
                    a = n0 * Xa[v, 0] + n1 * Xa[v, 1] + n2 * Xa[v, 2]
                    b = n0 * Xb[v, 0] + n1 * Xb[v, 1] + n2 * Xb[v, 2]
                    lower = min(lower, a, b)
            best = max(best, lower - upper)
        out[p] = best - extra[p]
