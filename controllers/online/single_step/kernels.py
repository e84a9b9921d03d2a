r"""The arithmetic of a :class:`~controllers.SingleStepAvoidance` tick, compiled by numba.

The single-step QP is declared by the same pieces as the look-ahead one (:mod:`avoidance.terms`);
these kernels fill its data in place, fused, because a tick's own arithmetic works on vectors of
2 to 7 entries, where a numpy call costs half a microsecond whatever its size. Pinocchio still
does the kinematics and dynamics and OSQP the QP. The scalar formulas are the ones the pieces
use (:mod:`avoidance.terms.formulas`); the tests check that these kernels give the pieces' own
numpy data.

Conventions: Pinocchio's world joint Jacobian ``J6`` (``data.J``, (6, nv), rows linear then
angular, at the world origin) and its time derivative ``dJ6`` (``data.dJ``); points at world
positions ``P`` (k, 3) (m); ``support[k, c]`` is 1 where joint column ``c`` moves point ``k``.
Constants travel in one-element record arrays with named fields (:data:`PAIR_CONSTANTS`,
:data:`QP_CONSTANTS`), read by name (``pc["dt"]``). Every output buffer is preallocated by the
caller and written in place;
the constraint matrix is written in its CSC data order, column by column: the pair rows, the
torque rows, then the column's joint row.

Compiled on first use and cached on disk (``cache=True``); the controller calls every kernel
once when it is built, so no tick compiles. With ``NUMBA_DISABLE_JIT=1`` they run as plain
Python, with the same results.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from avoidance.terms.formulas import (
    approach_distance,
    barrier_bound,
    braking_along_stop,
    braking_bound,
    braking_decelerations,
    clearance_weight,
    joint_barrier_lower,
    joint_barrier_upper,
    material_point,
    next_tick_bound,
)

__all__ = [
    "PAIR_CONSTANTS",
    "QP_CONSTANTS",
    "finish",
    "frame_terms",
    "joint_bounds",
    "joint_task_cost",
    "null_space_cost",
    "pair_bounds",
    "plan_task",
    "row_data",
    "task_cost",
    "wall_pairs",
]

_INF = 1e30  # OSQP's infinity
_OPTIONS = {"cache": True, "nogil": True, "error_model": "numpy"}

#: The pair rows' constants: barrier ``c0 = a0 a1`` and ``c1 = a0 + a1`` (1/s^2, 1/s), the
#: period ``dt`` (s), ``safety`` (m), the braking row's largest ``b`` (m/s^2), the share of
#: the torque limits' deceleration a pair's ``b`` is (``braking_share`` over
#: :func:`~avoidance.terms.formulas.braking_peak`) and its ``k`` (1/s), the activation's
#: look-ahead (s) and distance (m).
_PAIR_NAMES = "c0 c1 dt safety brake_b brake_share brake_k look_ahead activation"
PAIR_CONSTANTS = np.dtype([(name, np.float64) for name in _PAIR_NAMES.split()])
#: The QP's constants: the null-space term's weights ``w k_d``, ``w k_g``, ``w k_p``, the
#: influence distance (m), the joint barrier's ``b0``, ``b1`` (1/s), ``1 / dt`` and the
#: binding threshold of a multiplier (relative).
_QP_NAMES = "w_damp w_grad w_posture influence b0 b1 inv_dt binding"
QP_CONSTANTS = np.dtype([(name, np.float64) for name in _QP_NAMES.split()])


@njit(**_OPTIONS)
def frame_terms(J6, dJ6, v, P, support, Jp, B, Pd):
    """Every point's Jacobian, velocity and classical acceleration, from the joints' ones.

    Per point ``k``: ``Jp[k]`` (3, nv), its LOCAL_WORLD_ALIGNED linear Jacobian; ``Pd[k]``
    (3,), its velocity (m/s); ``B[k]`` (3,), its classical acceleration at zero joint
    acceleration (m/s^2): ``a_o + alpha x p + omega x p_dot`` with ``(a_o, alpha) = dJ6 v`` and
    ``omega`` the angular part of ``J6 v``, both over the point's support.
    """
    for k in range(P.shape[0]):
        m = material_point(J6, dJ6, v, P[k, 0], P[k, 1], P[k, 2], support[k], Jp[k])
        Pd[k, 0], Pd[k, 1], Pd[k, 2], B[k, 0], B[k, 1], B[k, 2] = m


@njit(**_OPTIONS)
def wall_pairs(Jp, B, P, Pd, point_frames, walls, wall_offsets, gJ, d, dd, ddd):
    """Every (point, static wall) pair's distance terms.

    Per pair ``r = i * walls + j`` (point-major): the row ``gJ[r] = g_j . Jp`` (nv,), the
    distance ``d`` (m), its rate ``dd`` (m/s) and its acceleration at zero joint acceleration
    ``ddd = g_j . B`` (m/s^2) of point ``i`` (frame ``point_frames[i]``) and wall ``j`` (unit
    normal ``walls[j]``; ``wall_offsets[i, j]``: the wall's offset plus the point's radius, m).
    """
    m, o, n = point_frames.shape[0], walls.shape[0], gJ.shape[1]
    for i in range(m):
        k = point_frames[i]
        for j in range(o):
            r = i * o + j
            gx, gy, gz = walls[j, 0], walls[j, 1], walls[j, 2]
            for c in range(n):
                gJ[r, c] = gx * Jp[k, 0, c] + gy * Jp[k, 1, c] + gz * Jp[k, 2, c]
            d[r] = gx * P[k, 0] + gy * P[k, 1] + gz * P[k, 2] - wall_offsets[i, j]
            dd[r] = gx * Pd[k, 0] + gy * Pd[k, 1] + gz * Pd[k, 2]
            ddd[r] = gx * B[k, 0] + gy * B[k, 1] + gz * B[k, 2]


@njit(**_OPTIONS)
def pair_bounds(
    d, dd, ddd, gJ, M, h, torque_bounds, joints, work, brake, last, constants, lower, upper, state
):  # fmt: skip
    """The pair rows' lower bounds; returns (rows on, the smallest distance in m).

    First each pair's braking deceleration ``brake`` (m/s^2) from the torque limits
    (``torque_bounds`` (2, nv), N m; ``M`` upper triangle read, ``h`` N m) and the joints'
    acceleration bounds (``joints`` (2, nv), rad/s^2, as :func:`joint_bounds` fills them):
    :func:`~avoidance.terms.braking.braking_decelerations` (``work``: its scratch), lowered to
    what it falls to by the end of the pair's stop (``last``: the last tick's, (P,), m/s^2;
    :func:`~avoidance.terms.formulas.braking_along_stop`).

    A pair's row is on (``state`` 1, else 0) when its approach distance (with its stopping
    distance at the largest braking deceleration) is below the activation distance; its bound
    on ``g J a`` is then the tightest of the barrier, next-tick and braking bounds
    (``lower[:pairs]``, m/s^2; the braking row at the pair's own deceleration ``brake``,
    m/s^2), else no bound (``-1e30``); no upper bound (``1e30``).
    """
    pc = constants[0]
    lo, hi = torque_bounds[0], torque_bounds[1]
    share = pc["brake_share"]
    braking_decelerations(M, h, lo, hi, gJ, ddd, _INF, share, joints[0], joints[1], work, brake)
    braking_along_stop(brake, last, dd, pc["dt"], pc["brake_b"])
    half_inverse_b = 0.5 / pc["brake_b"]
    on = 0
    smallest = math.inf
    for i in range(d.shape[0]):
        upper[i] = _INF
        di, ri, bi = d[i], dd[i], brake[i]
        smallest = min(smallest, di)
        if approach_distance(di, ri, pc["look_ahead"], half_inverse_b) < pc["activation"]:
            gap = di - pc["safety"]
            barrier = barrier_bound(gap, ri, ddd[i], pc["c0"], pc["c1"])
            next_tick = next_tick_bound(gap, ri, ddd[i], pc["dt"])
            braking = braking_bound(gap, ri, ddd[i], bi, pc["brake_k"])
            lower[i] = max(barrier, next_tick, braking)
            state[i] = 1
            on += 1
        else:
            lower[i] = -_INF
            state[i] = 0
    return on, smallest


@njit(**_OPTIONS)
def task_cost(Jp, B, P, v, x_ref, xd_ref, xdd_ref, kp, kv, axis_w2, p_rows, p_cols, p_reg, Px, q):
    """The Cartesian task's Hessian and linear term, in place; returns the task error (m).

    ``1/2 |S (J a + Jdot v - x*)|^2`` with the tool's (frame 0) PD acceleration
    ``x* = xdd_ref + kv (xd_ref - xd) + kp (x_ref - x)`` on the axes weighted by ``axis_w2``;
    ``Px`` (P's upper triangle in CSC order, entries ``(p_rows, p_cols)``) also takes the
    constant diagonal ``p_reg`` (the other terms' weights); ``q`` is overwritten.
    """
    n = v.shape[0]
    for c in range(n):
        q[c] = 0.0
    err2 = 0.0
    for r in range(3):
        w2 = axis_w2[r]
        e = x_ref[r] - P[0, r]
        err2 += w2 * e * e
        xd = 0.0
        for c in range(n):
            xd += Jp[0, r, c] * v[c]
        resid = w2 * (B[0, r] - (xdd_ref[r] + kv[r] * (xd_ref[r] - xd) + kp[r] * e))
        for c in range(n):
            q[c] += Jp[0, r, c] * resid
    for i in range(Px.shape[0]):
        a, b = p_rows[i], p_cols[i]
        s = p_reg[i]
        for r in range(3):
            s += axis_w2[r] * Jp[0, r, a] * Jp[0, r, b]
        Px[i] = s
    return math.sqrt(err2)


@njit(**_OPTIONS)
def joint_task_cost(a_star, Px_joint, Px, q):
    """The joint task ``1/2 |a - a*|^2``: ``Px`` its constant Hessian, ``q = -a*``."""
    for c in range(a_star.shape[0]):
        q[c] = -a_star[c]
    for i in range(Px.shape[0]):
        Px[i] = Px_joint[i]


@njit(**_OPTIONS)
def plan_task(starts, a, dq, vel, q0, s, q, v, kp, kv, out):
    """The task of tracking a joint plan at ``s`` (s) after its start, on a vector space.

    The plan holds acceleration ``a[k]`` (N, nv) over stage ``k`` from ``starts[k]`` (N,)
    with displacement ``dq[k]`` and velocity ``vel[k]`` at the stage's start, from ``q0``
    (:class:`~controllers.online.horizon.plan.JointPlan`). ``out`` (nv,) gets
    ``a_plan + kv (v_plan - v) + kp (q_plan - q)`` (rad/s^2); returns ``|q_plan - q|`` (rad).
    Valid where the configuration space is one (``integrate(q, dq) = q + dq``), which the
    caller checks.
    """
    k = 0
    while k + 1 < starts.shape[0] and starts[k + 1] <= s:
        k += 1
    u = s - starts[k]
    err2 = 0.0
    for i in range(out.shape[0]):
        ai = a[k, i]
        e = q0[i] + (dq[k, i] + u * vel[k, i] + 0.5 * u * u * ai) - q[i]
        out[i] = ai + kv * (vel[k, i] + u * ai - v[i]) + kp * e
        err2 += e * e
    return math.sqrt(err2)


@njit(**_OPTIONS)
def null_space_cost(v, d, gJ, min_distance, posture_error, constants, q):
    """Adds the null-space term's linear part, ``-w a_n``, to ``q``.

    ``a_n = k_g grad H - k_d v + k_p e_posture``, ``grad H`` from the pairs within the
    influence distance (:func:`~avoidance.terms.formulas.clearance_weight`).
    """
    qc = constants[0]
    n, pairs = v.shape[0], d.shape[0]
    for c in range(n):
        q[c] += qc["w_damp"] * v[c] - qc["w_posture"] * posture_error[c]
    if pairs and qc["w_grad"] != 0.0 and min_distance < qc["influence"]:
        for r in range(pairs):
            w = qc["w_grad"] * clearance_weight(d[r], qc["influence"])
            if w != 0.0:
                for c in range(n):
                    q[c] -= w * gJ[r, c]


@njit(**_OPTIONS)
def joint_bounds(q, v, constants, limits, position_limits, out):
    """Every joint's acceleration bounds (rad/s^2) into ``out`` (2, nv): its joint row's.

    The tightest of the position barrier (``limits[0:2]``: q_min, q_max; when
    ``position_limits``) and the next tick's velocity (``limits[2]``: v_max), within OSQP's
    infinity. A joint so fast at a limit that its barrier asks more than the velocity row
    lets it brake in one tick (the bounds would cross, and OSQP refuse them) brakes as hard as
    that row allows.
    """
    qc = constants[0]
    for c in range(v.shape[0]):
        step = limits[2, c] * qc["inv_dt"]
        lo, hi = -step - v[c] * qc["inv_dt"], step - v[c] * qc["inv_dt"]
        if position_limits:
            low = joint_barrier_lower(q[c], v[c], limits[0, c], qc["b0"], qc["b1"])
            high = joint_barrier_upper(q[c], v[c], limits[1, c], qc["b0"], qc["b1"])
            lo, hi = max(lo, min(low, hi)), min(hi, max(high, lo))
        out[0, c], out[1, c] = max(lo, -_INF), min(hi, _INF)


@njit(**_OPTIONS)
def row_data(
    M, h, v, q, gJ, constants, limits, torque_bounds, position_limits, joints, lower, upper, A
):
    """The torque and joint rows' bounds and the constraint matrix, in place.

    Torque rows ``-tau_max - h <= M a <= tau_max - h`` (``torque_bounds`` (2, nv)); joint rows
    the tightest of the position barrier (``limits[0:2]``: q_min, q_max; when
    ``position_limits``) and the next tick's velocity (``limits[2]``: v_max); ``A`` (nv, pairs
    + nv + 1): per column, its pair rows ``gJ``, its torque rows (``M``'s upper triangle read)
    and its joint row's 1. Bounds stay within OSQP's infinity.
    """
    n, pairs = v.shape[0], gJ.shape[0]
    joint_bounds(q, v, constants, limits, position_limits, joints)
    for c in range(n):
        lower[pairs + c] = max(torque_bounds[0, c] - h[c], -_INF)
        upper[pairs + c] = min(torque_bounds[1, c] - h[c], _INF)
        lower[pairs + n + c], upper[pairs + n + c] = joints[0, c], joints[1, c]
        for r in range(pairs):
            A[c, r] = gJ[r, c]
        for r in range(n):
            A[c, pairs + r] = M[c, r] if c <= r else M[r, c]


@njit(**_OPTIONS)
def finish(M, a, h, y, pairs, constants, torque_bounds, state, tau):
    """The accepted solution's torque, and its binding pair rows; returns their count.

    ``tau = M a + h`` (N m; ``M`` read from its upper triangle) within the torque limits, into
    ``tau``; the pair rows whose multiplier exceeds ``binding (1 + max |y|)`` (the rule of
    :meth:`~avoidance.qp.Assembly.binding`) are marked 2 in ``state``.
    """
    n = a.shape[0]
    for i in range(n):
        s = h[i]
        for j in range(n):
            s += (M[i, j] if i <= j else M[j, i]) * a[j]
        tau[i] = max(min(s, torque_bounds[1, i]), torque_bounds[0, i])
    largest = 0.0
    for i in range(y.shape[0]):
        largest = max(largest, abs(y[i]))
    floor = constants[0]["binding"] * (1.0 + largest)
    binding = 0
    for i in range(pairs):
        if abs(y[i]) > floor:
            state[i] = 2
            binding += 1
    return binding
