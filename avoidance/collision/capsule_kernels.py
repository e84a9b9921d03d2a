"""Capsules against the obstacles of a cell and against each other, compiled by numba.

A robot capsule is a segment ``a b`` with a radius ``r``; its signed distance to a convex
obstacle is ``min_s sd(a + s (b - a)) - r`` over ``s`` in [0, 1], ``sd`` the obstacle's signed
distance, convex in the point, so convex in ``s``:

- a wall: ``sd`` is linear, the minimum is at an end;
- a ball: the segment's closest point to the centre (closed form);
- a capsule: the two segments' closest points (closed form, Ericson's *Real-Time Collision
  Detection* 5.1.9);
- a box: outside, the least of a convex piecewise quadratic (closed form on each piece
  between the faces' planes);
- a cylinder, or a segment that meets a box: a bisection on the sign of the distance's slope
  along the segment (:data:`BISECTIONS` steps: to 2.3e-10 of the segment), on the exact signed
  distance in body axes;
- two robot capsules: the segments' closest points.

Obstacles are rows of a float array (:data:`FIELDS`): kind, centre, rotation (row-major, body
axes as columns), half extents, radius, half length, the bounding ball's radius; a wall's
normal is its centre field and its offset its radius field. A pair whose bounding balls are
farther apart than ``reach`` is *far*: its terms are the balls' (a lower bound of the distance);
a box or a cylinder is far when its own distance to the capsule's bounding ball is.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["BISECTIONS", "BOX", "CAPSULE", "CYLINDER", "FIELDS", "MESH", "SPHERE", "WALL"]
__all__ += ["capsule_frames", "capsule_pairs", "parallel_rows", "place_ends"]

#: Obstacle kinds.
WALL, SPHERE, BOX, CAPSULE, CYLINDER, MESH = 0, 1, 2, 3, 4, 5
#: An obstacle row's fields: kind, centre (3), rotation (9), half extents (3), radius, half
#: length, bounding radius.
FIELDS = 19
#: Bisection steps on [0, 1]: 2^-32 = 2.3e-10 of the segment.
BISECTIONS = 32
_TINY = 1e-12


@njit(cache=True, nogil=True)
def place_ends(H, joint, local, ends):
    """Every capsule's ends in world axes: ``ends[c, k] = R local[c, k] + p``.

    ``H`` (J, 4, 4): the joints' placements (homogeneous); ``joint`` (C,): each capsule's row
    in ``H``; ``local`` (C, 2, 3) (m).
    """
    for c in range(local.shape[0]):
        h = H[joint[c]]
        for k in range(2):
            for i in range(3):
                ends[c, k, i] = h[i, 3]
                for j in range(3):
                    ends[c, k, i] += h[i, j] * local[c, k, j]


@njit(cache=True, nogil=True)
def _box(x, e, g):
    """A box's signed distance at body point ``x`` (half extents ``e``); gradient into ``g``."""
    q0, q1, q2 = abs(x[0]) - e[0], abs(x[1]) - e[1], abs(x[2]) - e[2]
    o0, o1, o2 = max(q0, 0.0), max(q1, 0.0), max(q2, 0.0)
    out = np.sqrt(o0 * o0 + o1 * o1 + o2 * o2)
    if out > 0.0:
        g[0], g[1], g[2] = (
            np.sign(x[0]) * o0 / out,
            np.sign(x[1]) * o1 / out,
            np.sign(x[2]) * o2 / out,
        )
        return out
    g[0] = g[1] = g[2] = 0.0
    k = 0 if q0 >= q1 and q0 >= q2 else (1 if q1 >= q2 else 2)
    g[k] = 1.0 if x[k] >= 0.0 else -1.0
    return max(q0, max(q1, q2))


@njit(cache=True, nogil=True)
def _cylinder(x, radius, half, g):
    """A cylinder's (axis: body z) signed distance at body point ``x``; gradient into ``g``."""
    rho = np.sqrt(x[0] * x[0] + x[1] * x[1])
    ux, uy = (x[0] / rho, x[1] / rho) if rho > _TINY else (1.0, 0.0)
    side, cap = rho - radius, abs(x[2]) - half
    up = 1.0 if x[2] >= 0.0 else -1.0
    if side > 0.0 and cap > 0.0:  # the rim
        out = np.sqrt(side * side + cap * cap)
        g[0], g[1], g[2] = ux * side / out, uy * side / out, up * cap / out
        return out
    if side >= cap:
        g[0], g[1], g[2] = ux, uy, 0.0
        return side
    g[0], g[1], g[2] = 0.0, 0.0, up
    return cap


@njit(cache=True, nogil=True)
def _solid(ob, p, g, work):
    """A box's or a cylinder's signed distance at world point ``p``; world gradient into ``g``."""
    x, gb = work[0], work[1]
    for i in range(3):
        x[i] = 0.0
        for j in range(3):
            x[i] += ob[4 + 3 * j + i] * (p[j] - ob[1 + j])  # R^T (p - c)
    if ob[0] == BOX:
        d = _box(x, ob[13:16], gb)
    else:
        d = _cylinder(x, ob[16], ob[17], gb)
    for i in range(3):
        g[i] = ob[4 + 3 * i] * gb[0] + ob[5 + 3 * i] * gb[1] + ob[6 + 3 * i] * gb[2]
    return d


@njit(cache=True, nogil=True)
def _at(a, b, s, p):
    for i in range(3):
        p[i] = a[i] + s * (b[i] - a[i])


@njit(cache=True, nogil=True)
def _slope(ob, a, b, s, p, g, work):
    """The solid's signed distance at ``p = a + s (b - a)`` and its slope along the segment."""
    _at(a, b, s, p)
    d = _solid(ob, p, g, work)
    return d, g[0] * (b[0] - a[0]) + g[1] * (b[1] - a[1]) + g[2] * (b[2] - a[2])


@njit(cache=True, nogil=True)
def _on_segment(ob, a, b, p, g, work):
    """The smallest signed distance of a solid over the segment; its point into ``p``.

    ``sd`` is convex along the segment, so the sign of its slope (any subgradient's) says on
    which side the minimum lies: a bisection, :data:`BISECTIONS` steps.
    """
    d, slope = _slope(ob, a, b, 0.0, p, g, work)
    if slope >= 0.0:
        return d
    d, slope = _slope(ob, a, b, 1.0, p, g, work)
    if slope <= 0.0:
        return d
    lo, hi = 0.0, 1.0
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        d, slope = _slope(ob, a, b, mid, p, g, work)
        if slope > 0.0:
            hi = mid
        elif slope < 0.0:
            lo = mid
        else:
            return d
    d, slope = _slope(ob, a, b, 0.5 * (lo + hi), p, g, work)
    return d


@njit(cache=True, nogil=True)
def _dot(x0, x1, x2, y0, y1, y2):
    return x0 * y0 + x1 * y1 + x2 * y2


@njit(cache=True, nogil=True)
def _box_segment(ob, a, b, p, g, work, knots):
    """A box's smallest signed distance over the segment, its point into ``p``, gradient ``g``.

    Outside, the squared distance along the segment is a convex piecewise quadratic, its pieces
    between the parameters where a coordinate crosses a face's plane (at most six): the least
    of each piece's minimum is the segment's (closed form). A segment that meets the box falls
    back to the bisection of :func:`_on_segment`.
    """
    x0, u = work[2], work[3]
    for i in range(3):
        x0[i] = u[i] = 0.0
        for j in range(3):
            x0[i] += ob[4 + 3 * j + i] * (a[j] - ob[1 + j])
            u[i] += ob[4 + 3 * j + i] * (b[j] - a[j])
    knots[0], m = 0.0, 1
    for i in range(3):
        if abs(u[i]) > _TINY:
            for face in (-ob[13 + i], ob[13 + i]):
                s = (face - x0[i]) / u[i]
                if 0.0 < s < 1.0:
                    knots[m] = s
                    m += 1
    knots[m] = 1.0
    m += 1
    knots[:m].sort()
    best_s, best = 0.0, np.inf
    for k in range(m - 1):
        lo, hi = knots[k], knots[k + 1]
        mid = 0.5 * (lo + hi)
        num = den = 0.0
        for i in range(3):  # the axes outside on this piece, and their face
            xi = x0[i] + mid * u[i]
            face = ob[13 + i] if xi > ob[13 + i] else (-ob[13 + i] if xi < -ob[13 + i] else np.nan)
            if not np.isnan(face):
                num += (face - x0[i]) * u[i]
                den += u[i] * u[i]
        s = min(max(num / den, lo), hi) if den > 0.0 else lo
        f = 0.0
        for i in range(3):
            xi = x0[i] + s * u[i]
            out = max(abs(xi) - ob[13 + i], 0.0)
            f += out * out
        if f < best:
            best_s, best = s, f
    if best <= 0.0:  # the segment meets the box: the inside's distance
        return _on_segment(ob, a, b, p, g, work)
    _at(a, b, best_s, p)
    return _solid(ob, p, g, work)


@njit(cache=True, nogil=True)
def _segments(a, b, c, e, p, q):
    """The closest points ``p`` on ``a b`` and ``q`` on ``c e`` (Ericson 5.1.9); their distance."""
    u0, u1, u2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    w0, w1, w2 = e[0] - c[0], e[1] - c[1], e[2] - c[2]
    r0, r1, r2 = a[0] - c[0], a[1] - c[1], a[2] - c[2]
    A, E, F = (
        _dot(u0, u1, u2, u0, u1, u2),
        _dot(w0, w1, w2, w0, w1, w2),
        _dot(w0, w1, w2, r0, r1, r2),
    )
    if A <= _TINY and E <= _TINY:
        s = t = 0.0
    elif A <= _TINY:
        s, t = 0.0, min(max(F / E, 0.0), 1.0)
    else:
        C = _dot(u0, u1, u2, r0, r1, r2)
        if E <= _TINY:
            s, t = min(max(-C / A, 0.0), 1.0), 0.0
        else:
            B = _dot(u0, u1, u2, w0, w1, w2)
            den = A * E - B * B
            s = min(max((B * F - C * E) / den, 0.0), 1.0) if den > _TINY * A * E else 0.0
            t = (B * s + F) / E
            if t < 0.0:
                s, t = min(max(-C / A, 0.0), 1.0), 0.0
            elif t > 1.0:
                s, t = min(max((B - C) / A, 0.0), 1.0), 1.0
    p[0], p[1], p[2] = a[0] + s * u0, a[1] + s * u1, a[2] + s * u2
    q[0], q[1], q[2] = c[0] + t * w0, c[1] + t * w1, c[2] + t * w2
    g0, g1, g2 = p[0] - q[0], p[1] - q[1], p[2] - q[2]
    return np.sqrt(_dot(g0, g1, g2, g0, g1, g2))


@njit(cache=True, nogil=True)
def _toward(p, q, fallback, n):
    """The unit vector from ``p`` to ``q`` into ``n`` (``fallback``'s where they meet)."""
    w0, w1, w2 = q[0] - p[0], q[1] - p[1], q[2] - p[2]
    norm = np.sqrt(_dot(w0, w1, w2, w0, w1, w2))
    if norm > _TINY:
        n[0], n[1], n[2] = w0 / norm, w1 / norm, w2 / norm
        return norm
    f = np.sqrt(_dot(fallback[0], fallback[1], fallback[2], fallback[0], fallback[1], fallback[2]))
    if f > _TINY:
        n[0], n[1], n[2] = fallback[0] / f, fallback[1] / f, fallback[2] / f
    else:
        n[0], n[1], n[2] = 0.0, 0.0, 1.0
    return norm


@njit(cache=True, nogil=True)
def _against(ob, a, b, r, reach, n, pa, pb, work, knots):
    """One capsule (axis ``a b``, radius ``r``) against one obstacle row; returns (d, near).

    The normal (capsule to obstacle) goes into ``n``, the witness on the axis into ``pa``, the
    obstacle's into ``pb``. ``work``: (6, 3) scratch, its last row zero; ``knots``: (8,) scratch.
    """
    kind = ob[0]
    if kind == WALL:
        normal = ob[1:4]
        da, db = normal @ a - ob[16], normal @ b - ob[16]
        pa[:] = a if da <= db else b
        sd = min(da, db)
        n[:] = -normal
        pb[:] = pa - sd * normal
        return sd - r, True
    mid, centre = work[4], ob[1:4]
    _at(a, b, 0.5, mid)
    w0, w1, w2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    half = 0.5 * np.sqrt(w0 * w0 + w1 * w1 + w2 * w2) + r  # the capsule's bounding ball
    if kind == BOX or kind == CYLINDER:
        gap = _solid(ob, mid, n, work) - half
        if gap > reach:  # far: the ball's terms (n is the gradient at the ball's centre)
            pa[:] = mid - (half - r) * n
            pb[:] = mid - (gap + half) * n
            n[:] = -n
            return gap, False
        if kind == BOX:
            sd = _box_segment(ob, a, b, pa, n, work, knots)
        else:
            sd = _on_segment(ob, a, b, pa, n, work)
        pb[:] = pa - sd * n
        n[:] = -n
        return sd - r, True
    if kind == CAPSULE or kind == MESH:
        gap = _toward(mid, centre, work[5], n) - half - ob[18]
        if gap > reach:  # far: the balls' terms
            pa[:] = mid + (half - r) * n
            pb[:] = centre - ob[18] * n
            return gap, False
        if kind == MESH:  # near: coal's (the caller's), the balls' gap until then
            return gap, True
    c, e = work[2], work[3]
    for i in range(3):  # a ball is a capsule of no length; a capsule's axis is its body z
        c[i] = centre[i] - ob[17] * ob[6 + 3 * i]
        e[i] = centre[i] + ob[17] * ob[6 + 3 * i]
    gap = _segments(a, b, c, e, pa, work[0])
    for i in range(3):
        work[5, i] = centre[i] - mid[i]
    _toward(pa, work[0], work[5], n)
    work[5] = 0.0
    pb[:] = work[0] - ob[16] * n
    return gap - ob[16] - r, True


@njit(cache=True, nogil=True)
def capsule_pairs(
    ends, radii, first, second, own, obstacles, reach, d, normals, axis, near, work, knots
):
    """Every pair's signed distance, normal and witness points.

    Args:
        ends: The capsules' axis ends (m, world), (C, 2, 3).
        radii: Their radii (m), (C,).
        first: Per pair its capsule, (P,).
        second: Per pair its obstacle (or, for a capsule pair, the other capsule), (P,).
        own: Per pair whether it is two capsules (self-collision), (P,).
        obstacles: The obstacles' rows (the module docstring), (O, FIELDS), at the tick's time.
        reach: The broad phase's distance (m).
        d: Out: signed distances (m), (P,).
        normals: Out: unit normals from the capsule to the other side, (P, 3).
        axis: Out: the witness points on the capsule's axis and on the other side (for a
            capsule pair, its axis; for an obstacle, its surface) (m, world), (P, 2, 3).
        near: Out: whether the pair's own distance was computed (else the bounding balls').
        work: Scratch, (6, 3), its last row zero (and left so).
        knots: Scratch, (8,).
    """
    for k in range(first.shape[0]):
        i, j = first[k], second[k]
        a, b = ends[i, 0], ends[i, 1]
        if own[k]:
            gap = _segments(a, b, ends[j, 0], ends[j, 1], axis[k, 0], axis[k, 1])
            for m in range(3):
                work[5, m] = ends[j, 0, m] + ends[j, 1, m] - a[m] - b[m]
            _toward(axis[k, 0], axis[k, 1], work[5], normals[k])
            work[5] = 0.0
            d[k], near[k] = gap - radii[i] - radii[j], True
            continue
        d[k], near[k] = _against(
            obstacles[j], a, b, radii[i], reach, normals[k], axis[k, 0], axis[k, 1], work, knots
        )


@njit(cache=True, nogil=True)
def parallel_rows(rows, d, reach, group, threshold, source, target, scale, kept):
    """The near pairs whose row is nearly parallel to an earlier near pair's of its group.

    Two capsules on one body against one face (the Panda's hand and its fingers over a table)
    give rows nearly alike, and OSQP then needs thousands of iterations; such a row's bound is
    better given to the earlier row (scaled by their norms' ratio) and the row left off. Each
    pair is compared with the earlier pairs of its ``group`` (P,) that are kept, so a target is
    never itself merged.

    Returns the count ``m``: ``source[:m]`` go into ``target[:m]``, ``scale[:m]`` the ratio of
    the target's row norm to the source's. ``kept``: (P,) scratch.
    """
    P = rows.shape[0]
    kept[:] = False
    m = 0
    for p in range(P):
        if d[p] > reach:
            continue
        norm_p = np.sqrt(rows[p] @ rows[p])
        merged = False
        for q in range(p):
            if not kept[q] or group[q] != group[p]:
                continue
            norm_q = np.sqrt(rows[q] @ rows[q])
            if norm_p * norm_q > 0.0 and rows[p] @ rows[q] > threshold * norm_p * norm_q:
                source[m], target[m], scale[m] = p, q, norm_q / norm_p
                m += 1
                merged = True
                break
        kept[p] = not merged
    return m


@njit(cache=True, nogil=True)
def capsule_frames(ends, rotations, centres):
    """Each capsule's frame as coal places a ``coal.Capsule``: its z axis along the segment.

    ``ends`` (C, 2, 3) (m); out: ``rotations`` (C, 3, 3), ``centres`` (C, 3) (m).
    """
    for c in range(ends.shape[0]):
        u0, u1, u2 = (
            ends[c, 1, 0] - ends[c, 0, 0],
            ends[c, 1, 1] - ends[c, 0, 1],
            ends[c, 1, 2] - ends[c, 0, 2],
        )
        norm = np.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        if norm < _TINY:
            u0, u1, u2 = 0.0, 0.0, 1.0
        else:
            u0, u1, u2 = u0 / norm, u1 / norm, u2 / norm
        if abs(u0) < 0.9:  # x = u x e_x, normalised
            x0, x1, x2 = 0.0, u2, -u1
        else:  # x = u x e_y
            x0, x1, x2 = -u2, 0.0, u0
        m = np.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
        x0, x1, x2 = x0 / m, x1 / m, x2 / m
        y0, y1, y2 = u1 * x2 - u2 * x1, u2 * x0 - u0 * x2, u0 * x1 - u1 * x0
        R = rotations[c]
        R[0, 0], R[1, 0], R[2, 0] = x0, x1, x2
        R[0, 1], R[1, 1], R[2, 1] = y0, y1, y2
        R[0, 2], R[1, 2], R[2, 2] = u0, u1, u2
        for i in range(3):
            centres[c, i] = 0.5 * (ends[c, 0, i] + ends[c, 1, i])
