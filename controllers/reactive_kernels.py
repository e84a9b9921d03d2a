r"""The arithmetic of a :class:`~controllers.reactive.ReactiveAvoidance` tick, compiled by numba.

A tick's own arithmetic works on vectors of 2 to 7 entries. As numpy calls it cost about half a
microsecond each, whatever the size, and a tick made some sixty of them; compiled, the whole of
it (points, distance rows and their bounds, the QP's data, the torque) is five calls. Pinocchio
still does the kinematics and dynamics and OSQP the QP: these kernels only combine what they
return.

Conventions: Pinocchio's world joint Jacobian ``J6`` (``data.J``, (6, nv), rows linear then
angular, at the world origin) and its time derivative ``dJ6`` (``data.dJ``); points at world
positions ``P`` (k, 3) (m); ``support[k, c]`` is 1 where joint column ``c`` moves point ``k``.
Every output buffer is preallocated by the caller and written in place.

The kernels are compiled on first use and cached on disk (numba's ``cache=True``); the
controller calls them once when it is built, so no tick pays for compilation. With
``NUMBA_DISABLE_JIT=1`` they run as plain Python, with the same results.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["finish", "frame_terms", "pair_bounds", "qp_data", "wall_pairs"]

_INF = 1e30  # OSQP's infinity
_OPTIONS = {"cache": True, "nogil": True, "error_model": "numpy"}

# indices into the float constants of pair_bounds
C0, C1, K2, DT, DS, BRAKE_B, BRAKE_K, BRAKE_T, ACTIVATION, HALF_INV_B = range(10)
PAIR_CONSTANTS = HALF_INV_B + 1  # their number
# indices into the float constants of qp_data
W_DAMP, W_GRAD, W_POSTURE, INFLUENCE, J0, J1, INV_DT = range(7)
QP_CONSTANTS = INV_DT + 1  # their number


@njit(**_OPTIONS)
def frame_terms(J6, dJ6, v, P, support, Jp, B, Pd):
    """Every point's Jacobian, velocity and classical acceleration, from the joints' ones.

    Per point ``k``: ``Jp[k]`` (3, nv), its LOCAL_WORLD_ALIGNED linear Jacobian; ``Pd[k]``
    (3,), its velocity (m/s); ``B[k]`` (3,), its classical acceleration at zero joint
    acceleration (m/s^2): ``a_o + alpha x p + omega x p_dot`` with ``(a_o, alpha) = dJ6 v`` and
    ``omega`` the angular part of ``J6 v``, both over the point's support.
    """
    nf, n = P.shape[0], v.shape[0]
    for k in range(nf):
        px, py, pz = P[k, 0], P[k, 1], P[k, 2]
        wx = wy = wz = 0.0  # angular velocity of the point's body
        ax = ay = az = 0.0  # dJ v: linear part at the origin
        bx = by = bz = 0.0  # dJ v: angular part
        vx = vy = vz = 0.0  # the point's velocity
        for c in range(n):
            if support[k, c]:
                ox, oy, oz = J6[3, c], J6[4, c], J6[5, c]
                jx = J6[0, c] + oy * pz - oz * py
                jy = J6[1, c] + oz * px - ox * pz
                jz = J6[2, c] + ox * py - oy * px
                vc = v[c]
                vx += jx * vc
                vy += jy * vc
                vz += jz * vc
                wx += ox * vc
                wy += oy * vc
                wz += oz * vc
                ax += dJ6[0, c] * vc
                ay += dJ6[1, c] * vc
                az += dJ6[2, c] * vc
                bx += dJ6[3, c] * vc
                by += dJ6[4, c] * vc
                bz += dJ6[5, c] * vc
            else:
                jx = jy = jz = 0.0
            Jp[k, 0, c] = jx
            Jp[k, 1, c] = jy
            Jp[k, 2, c] = jz
        Pd[k, 0], Pd[k, 1], Pd[k, 2] = vx, vy, vz
        B[k, 0] = ax + (by * pz - bz * py) + (wy * vz - wz * vy)
        B[k, 1] = ay + (bz * px - bx * pz) + (wz * vx - wx * vz)
        B[k, 2] = az + (bx * py - by * px) + (wx * vy - wy * vx)


@njit(**_OPTIONS)
def wall_pairs(Jp, B, P, Pd, point_frames, walls, wall_offsets, gJ, d, dd, ddd):
    """Every (point, static wall) pair's distance terms.

    Per pair ``r = i * walls + j`` (point-major): the distance Jacobian row
    ``gJ[r] = g_j . Jp`` (nv,), the distance ``d`` (m), its rate ``dd`` (m/s) and the
    acceleration term ``ddd = g_j . B`` (m/s^2) of point ``i`` (frame ``point_frames[i]``) and
    wall ``j`` (unit normal ``walls[j]``; ``wall_offsets[i, j]``: the wall's offset plus the
    point's radius, m).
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
def pair_bounds(d, dd, ddd, pc, lower, state):
    """The pair rows' bounds; returns (rows on, the smallest distance in m).

    The lower bounds (m/s^2) go into ``lower[:pairs]`` and the rows' state (0 off, 1 on) into
    ``state``. A row is on when the pair is nearer than the activation distance now, or will
    be after the braking time plus its stopping distance at the braking deceleration. Its
    bound on ``g J a`` is ``-ddd`` minus the smallest of the second-order barrier's
    ``-(c0 gap + c1 d_dot)``, the next tick's ``-k2 (gap + dt d_dot)`` and the braking row's
    ``-(d_dot (b / root + k) + k root)``, with ``gap = d - d_s`` and ``root = sqrt(2 b gap)``
    (``pc``: the constants, indexed by this module's ``C0`` ... ``HALF_INV_B``).
    """
    c0, c1, k2, dt, ds = pc[C0], pc[C1], pc[K2], pc[DT], pc[DS]
    b, k, tb, act, half_b = pc[BRAKE_B], pc[BRAKE_K], pc[BRAKE_T], pc[ACTIVATION], pc[HALF_INV_B]
    on = 0
    smallest = math.inf
    for i in range(d.shape[0]):
        di, ri = d[i], dd[i]
        smallest = min(smallest, di)
        closing = ri if ri < 0.0 else 0.0
        if di + tb * closing - closing * closing * half_b < act:
            gap = di - ds
            root = math.sqrt(2.0 * b * (gap if gap > 1e-9 else 1e-9))
            worst = min(c0 * gap + c1 * ri, k2 * (gap + dt * ri), ri * (b / root + k) + k * root)
            lower[i] = -ddd[i] - worst
            state[i] = 1
            on += 1
        else:
            lower[i] = -_INF
            state[i] = 0
    return on, smallest


@njit(**_OPTIONS)
def qp_data(
    Jp,
    B,
    P,
    M,
    h,
    v,
    q,
    x_ref,
    xd_ref,
    xdd_ref,
    kp,
    kv,
    axis_w2,
    d,
    gJ,
    min_distance,
    posture_error,
    a_star,
    fc,
    joint,
    position_limits,
    clamp,
    lu,
    qvec,
    Px,
    A,
    p_rows,
    p_cols,
    p_reg,
    Px_joint,
    joint_offsets,
    torque_rows,
):
    """The QP's data of a tick, in place; returns the task error (m).

    The cost's ``Px`` (P's upper triangle, CSC order, entries ``(p_rows, p_cols)``) and
    ``qvec``; the bounds ``lu`` (2, rows) of the torque and
    joint rows (the pair rows' are :func:`pair_bounds`'s); ``A`` (nv, pairs + nv + 1): per
    column of the constraint matrix, its pair rows ``gJ``, its torque rows (``M``, read from its
    upper triangle) and its joint row's 1.

    The task is the tool's (point 0) Cartesian PD acceleration on the axes weighted by
    ``axis_w2`` (0 or 1), or, when ``joint``, the joint acceleration ``a_star`` (its error is
    the caller's). The null-space term ``-w a_n`` of the cost's linear term: damping, the
    clearance gradient ``(d_inf - d)+ g J`` of the pairs when the nearest is within the
    influence distance, and the posture pull ``posture_error``. ``fc``: the float constants,
    indexed by this module's ``W_DAMP`` ... ``INV_DT``.
    """
    n, pairs = v.shape[0], d.shape[0]
    wd, wg, wp, infl = fc[W_DAMP], fc[W_GRAD], fc[W_POSTURE], fc[INFLUENCE]
    j0, j1, inv_dt = fc[J0], fc[J1], fc[INV_DT]
    for c in range(n):
        qvec[c] = wd * v[c] - wp * posture_error[c]
    if pairs and wg != 0.0 and min_distance < infl:
        for r in range(pairs):
            near = infl - d[r]
            if near > 0.0:
                for c in range(n):
                    qvec[c] -= wg * near * gJ[r, c]
    task_error = 0.0
    if joint:
        for c in range(n):
            qvec[c] -= a_star[c]
        for i in range(Px.shape[0]):
            Px[i] = Px_joint[i]
    else:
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
                qvec[c] += Jp[0, r, c] * resid
        task_error = math.sqrt(err2)
        for i in range(Px.shape[0]):
            a, b = p_rows[i], p_cols[i]
            s = p_reg[i]
            for r in range(3):
                s += axis_w2[r] * Jp[0, r, a] * Jp[0, r, b]
            Px[i] = s
    for c in range(n):
        # torque rows: -tau_max - h <= M a <= tau_max - h
        lu[0, pairs + c] = torque_rows[0, c] - h[c]
        lu[1, pairs + c] = torque_rows[1, c] - h[c]
        # joint rows: the tighter of the position barrier and the velocity limit
        base = -j1 * v[c] - (j0 * q[c] if position_limits else 0.0)
        lu[0, pairs + n + c] = max(base + joint_offsets[c], joint_offsets[n + c] - v[c] * inv_dt)
        lu[1, pairs + n + c] = min(
            base + joint_offsets[2 * n + c], joint_offsets[3 * n + c] - v[c] * inv_dt
        )
        for r in range(pairs):
            A[c, r] = gJ[r, c]
        for r in range(n):
            A[c, pairs + r] = M[c, r] if c <= r else M[r, c]
    if clamp:  # an absent limit stays OSQP's infinity, not beyond it
        for i in range(lu.shape[1]):
            lu[0, i] = max(lu[0, i], -_INF)
            lu[1, i] = min(lu[1, i], _INF)
    return task_error


@njit(**_OPTIONS)
def finish(M, a, h, y, pairs, dual_floor, torque_rows, state, tau):
    """The accepted solution's torque, and its binding rows; returns their count.

    ``tau = M a + h`` (N m; ``M`` read from its upper triangle) within the torque limits, into
    ``tau``; the pair rows whose multiplier ``y`` is below ``-dual_floor`` (a lower bound
    holding) are marked 2 in ``state``.
    """
    n = a.shape[0]
    for i in range(n):
        s = h[i]
        for j in range(n):
            s += (M[i, j] if i <= j else M[j, i]) * a[j]
        tau[i] = max(min(s, torque_rows[1, i]), torque_rows[0, i])
    binding = 0
    for i in range(pairs):
        if y[i] < -dual_floor:
            state[i] = 2
            binding += 1
    return binding
