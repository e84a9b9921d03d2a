"""The verified stop's arithmetic, compiled: path coefficients, torque, limits and travel.

The clearance side's kernels (points, fields, chord bounds) are in
:mod:`~avoidance.stops.field_kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from avoidance.cholesky import cholesky, cholesky_solve
from avoidance.stops.paths import stage_at

__all__ = [
    "acceleration_of",
    "assess",
    "at_rest",
    "broken_limit",
    "command_step",
    "far_clearance",
    "fill_batch",
    "fill_samples",
    "offset_fit",
    "plan_offset",
    "robust",
    "row_sums",
    "sample_points",
    "stage_bounds",
    "symmetric",
    "travel_bounds",
]


@njit(cache=True, nogil=True)
def stage_bounds(starts, vel, acc, sa, sb, qd_out, qdd_out):
    """Bounds on ``|q'|`` and ``|q''|`` over ``[sa, sb]`` of a path's stages, into the outputs."""
    n = vel.shape[1]
    for i in range(n):
        qd_out[i], qdd_out[i] = 0.0, 0.0
    S = starts.shape[0]
    for k in range(S):
        lo = starts[k]
        hi = starts[k + 1] if k + 1 < S else math.inf
        if hi < sa or lo > sb:
            continue
        u0, u1 = max(sa, lo) - lo, min(sb, hi) - lo
        for i in range(n):
            qd_out[i] = max(
                qd_out[i], abs(vel[k, i] + u0 * acc[k, i]), abs(vel[k, i] + u1 * acc[k, i])
            )
            qdd_out[i] = max(qdd_out[i], abs(acc[k, i]))


#: rad: how far past a joint limit (or past its start, where that is past it) a stop may go: the
#: QP holds a joint at its limit to its solver's tolerance, and a stop from there that goes a
#: micro-radian on is not one a joint's margin to its hard stop notices.
_JOINT_TOLERANCE = 1e-6


@njit(cache=True, nogil=True)
def broken_limit(s, q, qd, beta, v_max, q_min, q_max, flat):
    """0 where the stop keeps its limits at the samples; 1 velocity, 2 position limits.

    ``s`` (K,): the samples before the stop's end, the first its start; ``q`` (K, nq), ``qd``
    (K, nv): the path's configuration and first derivative there; the speed is ``qd sqrt(1 -
    2 beta s)``. A joint's limit is its ``v_max`` or its speed where the stop starts, the larger:
    a stop may not go faster than either (a state the QP put at a limit is over it by the
    solver's tolerance, and slowing down from it is what a stop does); likewise a position
    limit, or the start where that is past it, give or take :data:`_JOINT_TOLERANCE`.
    """
    K, n = qd.shape
    for j in range(K):
        w = math.sqrt(max(1.0 - 2.0 * beta * s[j], 0.0))
        for i in range(n):
            cap = max(v_max[i], abs(qd[0, i]) * math.sqrt(max(1.0 - 2.0 * beta * s[0], 0.0)))
            if abs(qd[j, i]) * w > cap * (1.0 + 1e-9):
                return 1
        if flat:
            for i in range(q.shape[1]):
                lo, hi = min(q_min[i], q[0, i]), max(q_max[i], q[0, i])
                if q[j, i] < lo - _JOINT_TOLERANCE or q[j, i] > hi + _JOINT_TOLERANCE:
                    return 2
    return 0


@njit(cache=True, nogil=True)
def fill_samples(starts, dq, vel, acc, origin, base, flat, s, Q, V, A):
    """The path's states at ``s`` (K,) into the RNEA batch ``Q`` (nq, K), ``V``, ``A`` (nv, K).

    ``Q`` holds ``base + dq`` where the configuration space is a vector space (``flat``);
    else the displacement, integrated by the caller.
    """
    n = dq.shape[1]
    for j in range(s.shape[0]):
        k, u = stage_at(starts, s[j] + origin)
        for i in range(n):
            d = dq[k, i] + u * vel[k, i] + 0.5 * u * u * acc[k, i]
            Q[i, j] = base[i] + d if flat else d
            V[i, j] = vel[k, i] + u * acc[k, i]
            A[i, j] = acc[k, i]


@njit(cache=True, nogil=True)
def assess(s, cgT, endT, lo, hi, Q, V, v_max, q_min, q_max, flat):
    """The largest deceleration the samples allow, and the limits at it, in one call.

    The samples span the whole stop: the last is where it comes to rest, so every sample
    counts (``1 - 2 beta s >= 0`` at each for ``beta <= 0.5 / s[-1]``). A sample's torque is
    affine in ``beta`` (``tau = k0 - beta k1``, the velocity terms quadratic in the path
    speed), so the two RNEA columns of :func:`fill_batch` give it exactly.

    Args:
        s: The samples' parameters (s), (K,), from 0 to the stop's end (> 0).
        cgT: RNEA at ``(q, q', q'')`` (N m), (nv, K): the torque at ``beta = 0``, ``k0``.
        endT: RNEA along the stop ending at the last sample (``beta_e = 0.5 / s[-1]``): the
            torque at ``beta_e``, so ``k1 = (k0 - endT) / beta_e``.
        lo: The lowest torque allowed (N m), (nv,).
        hi: The highest.
        Q: The samples' configurations (rad), (nq, K).
        V: The path's first derivative there (rad/s), (nv, K).
        v_max: Velocity limits (rad/s).
        q_min: Lower position limits (rad).
        q_max: Upper position limits (rad).
        flat: The configuration space is a vector space (position limits apply).

    Returns:
        ``(allowed, broken)``: the largest ``beta`` every sample allows (-1: none; it may
        exceed ``0.5 / s[-1]``, a stop shorter than the samples), and at ``beta = min(allowed,
        0.5 / s[-1])`` 0 (limits kept), 1 (velocity) or 2 (position).
    """
    K, n = s.shape[0], cgT.shape[0]
    k0, k1 = np.empty(n), np.empty(n)
    ends = 0.5 / s[K - 1]
    low, high = 0.0, math.inf
    for j in range(K):
        for i in range(n):
            k0[i] = cgT[i, j]
            k1[i] = (cgT[i, j] - endT[i, j]) / ends
        a, b = _beta_interval(k0, k1, lo, hi)
        low, high = max(low, a), min(high, b)
        if high < low or high <= 0.0:
            return -1.0, 0
    beta = min(high, ends)
    return high, broken_limit(s, Q.T, V.T, beta, v_max, q_min, q_max, flat)


@njit(cache=True, nogil=True)
def _beta_interval(k0, k1, lo, hi):
    """The ``beta`` with ``lo <= k0 - beta k1 <= hi`` for every joint: ``(low, high)``."""
    low, high = 0.0, math.inf
    for i in range(k0.shape[0]):
        if abs(k1[i]) < 1e-12:
            if k0[i] < lo[i] or k0[i] > hi[i]:
                return 1.0, 0.0  # empty
            continue
        b1, b2 = (k0[i] - hi[i]) / k1[i], (k0[i] - lo[i]) / k1[i]
        low = max(low, min(b1, b2))
        high = min(high, max(b1, b2))
    return low, high


@njit(cache=True, nogil=True)
def robust(clearance, start, error):
    """A pair's clearance on a plant up to ``error`` heavier than the model (m).

    A stop within the torque limits decelerates ``1 + error`` times less on such a plant, so
    its approach, ``start - clearance``, is that much longer: ``clearance - error * approach``.
    """
    return clearance - error * max(start - clearance, 0.0)


@njit(cache=True, nogil=True)
def sample_points(starts, origin, s_end, unit, out):
    """The samples of a stop ending at ``s_end``, sorted, into ``out``; their count.

    ``unit * s_end`` and both sides of every stage end inside it; -1 when ``out`` is too short.
    """
    K0 = unit.shape[0]
    m, j = 0, 0
    for k in range(starts.shape[0]):
        x = starts[k] - origin
        if x <= 0.0 or x >= s_end:
            continue
        while j < K0 and unit[j] * s_end < x * (1.0 - 1e-12):
            if m >= out.shape[0]:
                return -1
            out[m], m, j = unit[j] * s_end, m + 1, j + 1
        if m + 2 > out.shape[0]:
            return -1
        out[m], out[m + 1], m = x * (1.0 - 1e-12), x, m + 2
    while j < K0:
        if m >= out.shape[0]:
            return -1
        out[m], m, j = unit[j] * s_end, m + 1, j + 1
    return m


@njit(cache=True, nogil=True)
def travel_bounds(s, V, R, out):
    """How far each point can move along the samples' path (m), into ``out`` (m,).

    ``s`` (K,): the samples (the stop's whole range, stage ends on both sides); ``V`` (nv, K):
    the path's first derivative there (linear within a stage, so its largest magnitude on an
    interval is at an end); ``R`` (m, nv): the points' levers.
    """
    K, n = s.shape[0], V.shape[0]
    for k in range(R.shape[0]):
        total = 0.0
        for j in range(K - 1):
            h = s[j + 1] - s[j]
            rate = 0.0
            for i in range(n):
                rate += R[k, i] * max(abs(V[i, j]), abs(V[i, j + 1]))
            total += h * rate
        out[k] = total


@njit(cache=True, nogil=True)
def acceleration_of(M, h, tau, L, out):
    """``out = M^-1 (tau - h)`` (rad/s^2): what a torque does; ``M``'s upper triangle read.

    ``L`` (nv, nv): scratch for the Cholesky factor. False if ``M`` is not positive definite.
    """
    if not cholesky(M, L):
        return False
    for i in range(h.shape[0]):
        out[i] = tau[i] - h[i]
    cholesky_solve(L, out, out)
    return True


@njit(cache=True, nogil=True)
def symmetric(M, out):
    """``out``: ``M`` with its lower triangle from its upper (Pinocchio's CRBA fills the upper)."""
    n = M.shape[0]
    for i in range(n):
        for j in range(n):
            out[i, j] = M[i, j] if j >= i else M[j, i]


@njit(cache=True, nogil=True)
def command_step(M, h, tau, q, v, dt, flat, L, a, q1, v1, stepped):
    """What a torque held over one period does: its acceleration and the state it leads to.

    ``a = M^-1 (tau - h)`` (``M``'s upper triangle read; ``L`` scratch), then ``q1 = q + dt v +
    dt^2 a / 2`` (where ``flat``; else ``q1`` holds that displacement, integrated by the caller),
    ``v1 = v + dt a`` and ``stepped`` the displacement's magnitude per joint. False if ``M`` is
    not positive definite.
    """
    if not acceleration_of(M, h, tau, L, a):
        return False
    for i in range(v.shape[0]):
        step = dt * (v[i] + 0.5 * dt * a[i])
        q1[i] = q[i] + step if flat else step
        v1[i] = v[i] + dt * a[i]
        stepped[i] = abs(step)
    return True


@njit(cache=True, nogil=True)
def far_clearance(s, V, R, near, stepped, error, travel):
    """The stop's clearance from its start alone: ``near`` less each point's travel (m).

    ``near`` (m, o): the points' clearances at the tick's state, which the period's step
    (``stepped``, (nv,): its magnitude per joint) moves by at most the levers times it; each
    point then moves at most its travel along the samples (:func:`travel_bounds`), counted
    ``1 + error`` times for a plant that much heavier.
    """
    travel_bounds(s, V, R, travel)
    low = math.inf
    for k in range(near.shape[0]):
        moved = 0.0
        for i in range(R.shape[1]):
            moved += R[k, i] * stepped[i]
        for o in range(near.shape[1]):
            low = min(low, near[k, o] - moved - (1.0 + error) * travel[k])
    return low


@njit(cache=True, nogil=True)
def at_rest(v, tol):
    """Whether every joint is slower than ``tol`` (rad/s)."""
    for i in range(v.shape[0]):
        if abs(v[i]) >= tol:
            return False
    return True


@njit(cache=True, nogil=True)
def fill_batch(starts, dq, vel, acc, origin, base, flat, s, Q, V, A):
    """One RNEA batch of 2 K columns for K samples ``s`` (``s[-1] > 0``).

    ``(q, q', q'')``, the torque of the path at its own speed (``beta = 0``), and ``(q, w q',
    w^2 q'' - beta_e q')`` with ``w^2 = 1 - 2 beta_e s``, ``beta_e = 0.5 / s[-1]``: the torque
    of the stop that comes to rest at the last sample (:func:`assess`'s inputs).

    ``Q`` (nq, >= 2K), ``V``, ``A`` (nv, >= 2K): written in their first 2 K columns; where the
    configuration space is not a vector space (``flat`` False) the first block holds the
    displacements, which the caller integrates and copies into the second.
    """
    K = s.shape[0]
    fill_samples(starts, dq, vel, acc, origin, base, flat, s, Q[:, :K], V[:, :K], A[:, :K])
    ends = 0.5 / s[K - 1]
    for j in range(K):
        w2 = max(1.0 - 2.0 * ends * s[j], 0.0)
        w = math.sqrt(w2)
        for i in range(Q.shape[0]):
            Q[i, K + j] = Q[i, j]
        for i in range(V.shape[0]):
            V[i, K + j] = w * V[i, j]
            A[i, K + j] = w2 * A[i, j] - ends * V[i, j]


@njit(cache=True, nogil=True)
def offset_fit(dq, dv, R, kp, kv, row_sums, bias, reserve, clearance):
    """A stop's clearance taken from a state ``(dq, dv)`` off it by a PD law; -inf if unfit.

    The law (``kp``, ``kv`` = ``2 sqrt(kp)``) keeps each joint within ``|dq| + |dv| / (e w)``
    of the stop (``w = sqrt(kp)``): each point within its levers ``R`` (m, nv) times that, taken
    off ``clearance``; it needs at most ``row_sums (kp |e| + kv |e'|)`` more torque (``row_sums``:
    the mass matrix's absolute row sums), which with ``|bias|`` must stay within ``reserve``.
    """
    n = dq.shape[0]
    w = math.sqrt(kp)
    stray = np.empty(n)
    for i in range(n):
        stray[i] = abs(dq[i]) + abs(dv[i]) / (math.e * w)
        rate = abs(dv[i]) + abs(dq[i]) * w / math.e
        if row_sums[i] * (kp * stray[i] + kv * rate) + abs(bias[i]) > reserve[i]:
            return -math.inf
    worst = 0.0
    for k in range(R.shape[0]):
        moved = 0.0
        for i in range(n):
            moved += R[k, i] * stray[i]
        worst = max(worst, moved)
    return clearance - worst


@njit(cache=True, nogil=True)
def row_sums(M, out):
    """The absolute row sums of the symmetric ``M`` (its upper triangle read), into ``out``."""
    n = M.shape[0]
    for i in range(n):
        total = 0.0
        for j in range(n):
            total += abs(M[i, j] if j >= i else M[j, i])
        out[i] = total


@njit(cache=True, nogil=True)
def plan_offset(starts, dq, vel, acc, origin, base, q1, v1, R, kp, kv, sums, bias, reserve, clear):
    """:func:`offset_fit` of the state ``(q1, v1)`` against a path's state at its origin.

    The path's stages (a configuration space that is a vector space: ``q = base + dq``).
    """
    n = dq.shape[1]
    k, u = stage_at(starts, origin)
    d, e = np.empty(n), np.empty(n)
    for i in range(n):
        d[i] = q1[i] - base[i] - (dq[k, i] + u * vel[k, i] + 0.5 * u * u * acc[k, i])
        e[i] = v1[i] - (vel[k, i] + u * acc[k, i])
    return offset_fit(d, e, R, kp, kv, sums, bias, reserve, clear)
