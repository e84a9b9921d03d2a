r"""Each pair's braking deceleration: what the torque and joint limits let the arm give it.

A pair's braking row counts on ``b``, the largest rate :math:`\ddot d = g J a + \ddot d_0` at
which the arm can open the pair at the tick's state. :func:`braking_decelerations` solves that
as the linear program

.. math::
    \max_a\; g J a + \ddot d_0 \quad\text{s.t.}\quad
    \tau_{min} \le M a + h \le \tau_{max}, \qquad a_{lo} \le a \le a_{hi},

with :math:`a_{lo}, a_{hi}` the joint rows' bounds (the position barriers and the next tick's
velocity limits). In the torques :math:`\tau' = M a` it is a box and :math:`n` general rows:
the box alone has its optimum at a vertex (every torque at the limit the sign of :math:`M^{-1}
(g J)^T` picks: the closed form of the torque limits alone), and a dual simplex from that vertex
adds the joint rows it breaks (a joint at a position or speed limit cannot give its share). A
few pivots on a table of :math:`n \times 2n`, compiled; nothing allocated. The program has no
solution when the joint rows ask more than the torques give (a joint too fast at its limit):
then ``b`` is the torque limits' alone, the joint rows being lost anyway.
"""

from __future__ import annotations

import math

from numba import njit

from avoidance.cholesky import cholesky, cholesky_inverse, cholesky_solve

__all__ = ["BRAKING_MIN", "braking_decelerations", "braking_scratch_shape"]

#: The smallest braking deceleration (m/s^2) a pair is given, where the torque limits leave it
#: (almost) none at the tick's state: the row then asks a slow approach, not an infinite one.
BRAKING_MIN = 0.1
_BIG = 1e29  # a bound at least this is none (OSQP's infinity is 1e30)
_TOL = 1e-9


def braking_scratch_shape(nv: int) -> tuple[int, int]:
    """The shape of :func:`braking_decelerations`'s ``work`` for ``nv`` joints."""
    return (2 * nv + 9, 2 * nv)


@njit(cache=True, nogil=True)
def braking_decelerations(
    M, h, tau_min, tau_max, rows, d_ddot0, b_max, share, a_lo, a_hi, work, out
):
    """Each pair's braking deceleration ``b`` (m/s^2) from the limits, into ``out`` (P,).

    ``M`` (nv, nv): the mass matrix, only its upper triangle read (as Pinocchio's ``crba``
    fills it); ``h`` (nv,): the bias torque (N m); ``tau_min``, ``tau_max`` (nv,): the torque
    limits (N m); ``rows`` (P, nv): each pair's ``g J``; ``d_ddot0`` (P,): its ``d_ddot`` at
    ``a = 0`` (m/s^2); ``a_lo``, ``a_hi`` (nv,): the joint rows' acceleration bounds (rad/s^2).
    ``out[p]`` is ``share`` of the program's optimum (module docstring), within
    ``[BRAKING_MIN, b_max]``: what the pair can count on, the other rows needing torque too.
    ``work``: :func:`braking_scratch_shape`, preallocated.
    """
    n = h.shape[0]
    L, w, rhs, a = work[:n, :n], work[2 * n + 5, :n], work[2 * n + 6, :n], work[2 * n + 7, :n]
    cholesky(M, L)
    inverse = False  # M^-1 in work[:n, n:], made once a program needs it
    for p in range(rows.shape[0]):
        cholesky_solve(L, rows[p], w)  # M^-1 (g J)^T: the objective in the torques
        best, unbounded, boxed = d_ddot0[p], False, True
        for i in range(n):  # the box's vertex, and its accelerations M^-1 (tau* - h)
            tau = tau_max[i] if w[i] > 0.0 else tau_min[i]
            boxed = boxed and abs(tau) < _BIG
            unbounded = unbounded or (abs(tau) >= _BIG and w[i] != 0.0)
            rhs[i] = tau - h[i]
            best += w[i] * rhs[i]
        if unbounded:  # a joint without a torque limit: as much as the cap
            out[p] = b_max
            continue
        cholesky_solve(L, rhs, a)
        if boxed and _outside(a, a_lo, a_hi) > _TOL:
            if not inverse:
                cholesky_inverse(L, work[2 * n + 6, :n], work[:n, n:])
                inverse = True
            best = _with_joint_rows(h, tau_min, tau_max, w, d_ddot0[p], a_lo, a_hi, work, best)
        out[p] = min(b_max, max(share * best, BRAKING_MIN))


@njit(cache=True, nogil=True)
def _outside(a, a_lo, a_hi):
    """How far the accelerations ``a`` are out of ``[a_lo, a_hi]`` at most (rad/s^2)."""
    worst = 0.0
    for i in range(a.shape[0]):
        worst = max(worst, a_lo[i] - a[i], a[i] - a_hi[i])
    return worst


@njit(cache=True, nogil=True)
def _with_joint_rows(h, tau_min, tau_max, w, d_ddot0, a_lo, a_hi, work, torques_only):
    """The program's optimum by the dual simplex from the box's vertex (module docstring).

    Variables ``x = (tau', r)`` (2 nv), ``tau' = M a`` within the torque limits less ``h``
    and ``r = M^-1 tau' = a`` within the joint rows' bounds; the table ``T`` (rows n..2n-1 of
    ``work``) holds ``x_basis + T x = 0`` (identity on the basic columns), ``d`` the reduced
    costs; ``M^-1`` is in ``work[:n, n:]``. Returns ``torques_only`` (the box's optimum) where
    the joint rows cannot be met.
    """
    n, N = h.shape[0], 2 * h.shape[0]
    T, d, x = work[n : 2 * n], work[2 * n], work[2 * n + 1]
    lb, ub, basis, basic = work[2 * n + 2], work[2 * n + 3], work[2 * n + 4], work[2 * n + 8]
    inv = work[:n, n:]
    for j in range(n):  # T = [-M^-1 | I]: r - M^-1 tau' = 0
        for i in range(n):
            T[i, j] = -inv[i, j]
            T[i, n + j] = 1.0 if i == j else 0.0
        lb[j], ub[j] = tau_min[j] - h[j], tau_max[j] - h[j]
        lb[n + j], ub[n + j] = a_lo[j], a_hi[j]
        d[j], d[n + j] = w[j], 0.0
        x[j] = ub[j] if w[j] > 0.0 else lb[j]  # nonbasic at the bound its cost picks
        basis[j] = n + j
        basic[j], basic[n + j] = 0.0, 1.0
    for _ in range(4 * N):  # a few pivots in practice; the cap keeps the tick bounded
        for i in range(n):  # the basic values from the nonbasic ones
            acc = 0.0
            for k in range(N):
                if basic[k] == 0.0:
                    acc -= T[i, k] * x[k]
            x[int(basis[i])] = acc
        row, gap = -1, _TOL
        for i in range(n):  # the basic variable furthest out of its bounds leaves
            b = int(basis[i])
            miss = max(lb[b] - x[b], x[b] - ub[b]) / (1.0 + abs(x[b]))
            if miss > gap:
                row, gap = i, miss
        if row < 0:
            break
        leaving = int(basis[row])
        below = x[leaving] < lb[leaving]
        enter, ratio = -1, math.inf
        for k in range(N):  # the dual ratio test: the entering variable keeps d's signs
            if basic[k] != 0.0 or abs(T[row, k]) <= _TOL:
                continue
            at_upper = x[k] >= ub[k]
            if (T[row, k] < 0.0) != at_upper if below else (T[row, k] > 0.0) != at_upper:
                r = abs(d[k] / T[row, k])
                if r < ratio:
                    enter, ratio = k, r
        if enter < 0:
            return torques_only  # no torque meets the joint rows
        _pivot(T, d, row, enter)
        x[leaving] = lb[leaving] if below else ub[leaving]
        basis[row] = enter
        basic[enter], basic[leaving] = 1.0, 0.0
    best = d_ddot0
    for j in range(n):
        best += w[j] * x[j]
    return best


@njit(cache=True, nogil=True)
def _pivot(T, d, row, enter):
    """The table and the reduced costs pivoted on ``T[row, enter]``."""
    p = T[row, enter]
    for k in range(T.shape[1]):
        T[row, k] /= p
    for i in range(T.shape[0]):
        if i != row:
            f = T[i, enter]
            if f != 0.0:
                for k in range(T.shape[1]):
                    T[i, k] -= f * T[row, k]
    f = d[enter]
    for k in range(T.shape[1]):
        d[k] -= f * T[row, k]
