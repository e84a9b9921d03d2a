r"""The scalar formulas of the avoidance rows, written once, compiled by numba.

Each is a numba ufunc: called on numpy arrays it broadcasts (the horizon form's pieces), called
on floats inside a compiled kernel it inlines (the single-step form's fused kernel). The lower
bounds are on ``g J a``, the distance's acceleration term in the joint accelerations ``a``
(m/s^2), given the pair's distance ``d`` (m), its rate ``d_dot`` (m/s) and ``d_ddot0``, the
distance's acceleration at ``a = 0`` (m/s^2); ``gap = d - d_s``.

- :func:`barrier_bound`: the second-order barrier
  :math:`\ddot d + c_1 \dot d + c_0\,gap \ge 0` with ``c0 = a0 a1``, ``c1 = a0 + a1``;
- :func:`next_tick_bound`: the distance after one tick ``dt`` (second-order Taylor) at least
  ``d_s``: :math:`gap + \dot d\,dt + \ddot d\,dt^2/2 \ge 0`;
- :func:`braking_bound`: the approach no faster than a stop at deceleration ``b`` allows,
  :math:`\dot d \ge -\sqrt{2 b\,gap}`, held as a barrier of gain ``k``;
- :func:`joint_barrier_lower`, :func:`joint_barrier_upper`: the second-order barrier on a joint
  position limit;
- :func:`clearance_weight`: the derivative of the gradient-projection criterion
  :math:`H = -\tfrac12 \sum ((d_{inf} - d)^+ / d_{inf})^2` in a pair's distance (1/m);
- :func:`approach_distance`: the distance a pair may reach before its rows can act: ``d`` less
  what it closes in ``look_ahead`` s and, with ``half_inverse_b = 1 / (2 b)``, its stopping
  distance at ``b``; a pair's rows are on when this is below the activation distance.
- :func:`braking_decelerations` (a compiled function on arrays, not a ufunc): each pair's
  ``b`` from the torque limits at the tick's state: ``share`` of the largest
  :math:`\ddot d = g J a + \ddot d_0` that torques within
  :math:`\tau_{min} \le M a + h \le \tau_{max}` give with every joint's acceleration
  within its limits' bounds, within ``[BRAKING_MIN, b_max]``;
  :func:`braking_along_stop` lowers it to its first-order value at the end of the pair's stop
  where it falls from tick to tick (the arm moving into poses that give less).

- :func:`material_point` (compiled, on arrays): a point fixed to a body, its Jacobian,
  velocity and classical bias acceleration from Pinocchio's world joint Jacobians (the
  single-step tick's points and the collision pairs' witness points).

With ``NUMBA_DISABLE_JIT=1`` they are plain numpy ufuncs (``numpy.vectorize``) with the same
values.
"""

from __future__ import annotations

import math

from numba import float64, njit, vectorize

from avoidance.terms.braking import BRAKING_MIN, braking_decelerations

__all__ = [
    "BRAKING_MIN",
    "approach_distance",
    "barrier_bound",
    "braking_along_stop",
    "braking_bound",
    "braking_decelerations",
    "braking_peak",
    "clearance_weight",
    "joint_barrier_lower",
    "joint_barrier_upper",
    "material_point",
    "next_tick_bound",
]

_OPTIONS = {"nopython": True, "cache": True}
_F3 = [float64(float64, float64, float64)]
_F4 = [float64(float64, float64, float64, float64)]
_F5 = [float64(float64, float64, float64, float64, float64)]

#: The smallest gap (m) under the braking bound's root: the bound stays finite at the wall.
BRAKING_FLOOR = 1e-9


@vectorize(_F5, **_OPTIONS)
def barrier_bound(gap, d_dot, d_ddot0, c0, c1):
    """Lower bound (m/s^2) of the second-order barrier ``d_dd + c1 d_dot + c0 gap >= 0``."""
    return -d_ddot0 - (c0 * gap + c1 * d_dot)


@vectorize(_F4, **_OPTIONS)
def next_tick_bound(gap, d_dot, d_ddot0, dt):
    """Lower bound (m/s^2) keeping ``gap + d_dot dt + d_dd dt^2 / 2 >= 0`` after one tick."""
    return -d_ddot0 - (gap + d_dot * dt) * (2.0 / (dt * dt))


@vectorize(_F5, **_OPTIONS)
def braking_bound(gap, d_dot, d_ddot0, b, k):
    """Lower bound (m/s^2) of ``d_dot >= -sqrt(2 b gap)`` held as a barrier of gain ``k``."""
    root = math.sqrt(2.0 * b * (gap if gap > BRAKING_FLOOR else BRAKING_FLOOR))
    return -d_ddot0 - (d_dot * (b / root + k) + k * root)


@vectorize(_F5, **_OPTIONS)
def joint_barrier_lower(q, v, q_min, b0, b1):
    """Lower bound (rad/s^2) on a joint's acceleration from its barrier at ``q_min``."""
    return -(b0 + b1) * v - b0 * b1 * (q - q_min)


@vectorize(_F5, **_OPTIONS)
def joint_barrier_upper(q, v, q_max, b0, b1):
    """Upper bound (rad/s^2) on a joint's acceleration from its barrier at ``q_max``."""
    return -(b0 + b1) * v + b0 * b1 * (q_max - q)


@vectorize([float64(float64, float64)], **_OPTIONS)
def clearance_weight(d, influence):
    """``dH/dd`` of the clearance criterion (1/m): ``(influence - d)+ / influence^2``."""
    near = influence - d
    return near / (influence * influence) if near > 0.0 else 0.0


@vectorize(_F4, **_OPTIONS)
def approach_distance(d, d_dot, look_ahead, half_inverse_b):
    """``d`` less the distance closed in ``look_ahead`` s and the stopping distance (m)."""
    closing = d_dot if d_dot < 0.0 else 0.0
    return d + look_ahead * closing - closing * closing * half_inverse_b


def braking_peak(c0: float, c1: float) -> float:
    r"""The most the rows ask along the braking curve, in units of its ``b`` (dimensionless).

    On the curve :math:`\dot d = -\sqrt{2 b\,gap}` the braking row asks :math:`\ddot d = b`
    and the barrier :math:`c_1 \sqrt{2 b\,gap} - c_0\,gap`, at most :math:`c_1^2 b / (2
    c_0)` (``2 b`` for equal gains): a pair's ``b`` is its share of the torque limits'
    deceleration divided by this, so that no row on the curve asks more than that share.
    """
    return max(1.0, c1 * c1 / (2.0 * c0))


@njit(cache=True, nogil=True)
def braking_along_stop(b, last, d_dot, dt, b_max):
    """Each pair's ``b`` (m/s^2, in place) lowered to what it falls to by the end of its stop.

    ``b`` holds the deceleration at this state, ``last`` the one at the last tick (0: none yet;
    overwritten with ``b``), ``d_dot`` (m/s) the pairs' distance rates and ``dt`` (s) the
    period. Where ``b`` falls (the arm moving into a pose whose torque limits give less along
    the pair) while the pair closes, ``b`` becomes its first-order value at the end of the stop
    it brakes for, ``b + (db/dt) |d_dot| / b``, but no less than half of ``b`` (a pair whose
    terms jump, as a collision pair's when its closest points move to another vertex, would
    otherwise extrapolate the jump); then at most ``b_max``. A fall to less than half in one
    tick is a jump of state (a new motion), not a motion, and is let be.
    """
    for p in range(b.shape[0]):
        now, before = b[p], last[p]
        last[p] = now
        if 0.5 * before < now < before and d_dot[p] < 0.0:  # more: a jump of state
            now = max(now + (now - before) / dt * (-d_dot[p] / now), 0.5 * now)
        b[p] = min(now, b_max)


@njit(cache=True, nogil=True)
def material_point(J6, dJ6, v, px, py, pz, support, J):
    """A point fixed to a body: its Jacobian into ``J``; returns its velocity and bias.

    ``J6``, ``dJ6``: Pinocchio's world joint Jacobian and its time variation (6, nv) (at the
    world origin, linear then angular); ``v`` (nv,) (rad/s); ``(px, py, pz)`` the point (m,
    world); ``support[c]`` whether column ``c`` moves its body. ``J`` (3, nv) gets the point's
    LOCAL_WORLD_ALIGNED linear Jacobian. Returns ``(vx, vy, vz, bx, by, bz)``: its velocity
    ``J v`` (m/s) and its classical acceleration at zero joint acceleration ``a_o + alpha x p +
    omega x p_dot`` (m/s^2), with ``(a_o, alpha) = dJ6 v`` and ``omega`` the angular part of
    ``J6 v``, both over the support (a tuple: nothing is allocated).
    """
    wx = wy = wz = 0.0  # angular velocity of the point's body
    ax = ay = az = 0.0  # dJ v: linear part at the origin
    bx = by = bz = 0.0  # dJ v: angular part
    vx = vy = vz = 0.0  # the point's velocity
    for c in range(v.shape[0]):
        if support[c]:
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
        J[0, c], J[1, c], J[2, c] = jx, jy, jz
    return (
        vx,
        vy,
        vz,
        ax + (by * pz - bz * py) + (wy * vz - wz * vy),
        ay + (bz * px - bx * pz) + (wz * vx - wx * vz),
        az + (bx * py - by * px) + (wx * vy - wy * vx),
    )
