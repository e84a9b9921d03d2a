r"""A stop's clearance for the robot's own collision geometry: exact at samples, bounded between.

The points and link capsules a stop checks (:mod:`~avoidance.stops.clearance`) leave out what
:class:`~avoidance.collision.CollisionPairs` keeps clear: the URDF's convex hulls and shapes,
against the obstacles and against each other (the self-collision pairs).
:class:`GeometryClearance` gives a lower bound on their clearance over a whole stop:

- **at a sample** each pair's distance is coal's, between the two shapes placed there;
- **between two samples** ``a`` and ``b`` the pair is bounded through a separating plane, the
  one coal's normal gives at ``a`` and the one at ``b``: for any unit ``n`` the signed distance
  of two convex shapes is at least ``min_B n . y - max_A n . x``. Each shape is the hull of its
  points (a hull's vertices, a box's corners; a sphere or a capsule its centre or axis ends
  and its radius), and each point's ``n . x`` stays within its chord plus the curve's sag
  ``h^2 |x''| / 8`` (:func:`~avoidance.stops.levers.curvature_bound`, the body's bounding
  ball's levers), a second-order bound: a stop that slides along an obstacle at the level is
  shown clear, as the points' are. A still wall's plane is the wall's own, so against walls
  the bound is the points' chord bound of every vertex. A moving obstacle's displacement over
  the interval is taken off (its motion taken as monotone over an interval, as the points' side
  takes it). An interval whose bound is below the floor is halved while the budget lasts;
- **far from everything** the start alone is enough: a pair's bounding balls' distance less its
  whole travel over the stop, with no coal call. The cost grows with the near pairs.

An obstacle that turns (:attr:`~avoidance.convex_solid.ConvexSolid.turning`) moves by at most
its bounding radius times the angle it turns, about its centre, besides its centre's travel.
"""

from __future__ import annotations

import itertools
import math
from typing import Any, NamedTuple

import coal
import numpy as np
import pinocchio as pin

from avoidance.collision.twins import shape_points
from avoidance.geometry import Wall
from avoidance.stops.field_kernels import body_points
from avoidance.stops.geometry_kernels import body_sags, interval_travels, plane_bounds
from avoidance.stops.levers import lever_bounds
from avoidance.stops.paths import JointPath

__all__ = ["GeometryClearance", "support_points"]

#: A stop checked to no floor (its clearance a figure, a plan's) is computed at its samples for
#: the pairs that may come within this (m); the others report their start's bound, above it.
FIGURE = 0.1


def support_points(shape: Any) -> tuple[np.ndarray, float]:
    """Points (m, (k, 3), the shape's frame) and a radius: the shape is their hull grown by it.

    A convex hull its vertices, a box its corners, a sphere its centre and radius, a capsule its
    axis's ends and radius, a cylinder a polygon round each end's circle; another shape the
    points whose hull holds it (:func:`~avoidance.collision.twins.shape_points`).
    """
    if isinstance(shape, coal.Sphere):
        return np.zeros((1, 3)), float(shape.radius)
    if isinstance(shape, coal.Capsule):
        h = float(shape.halfLength)
        return np.array([[0.0, 0.0, h], [0.0, 0.0, -h]]), float(shape.radius)
    if isinstance(shape, coal.ConvexBase):
        return np.asarray(shape.points(), dtype=float).reshape(-1, 3), 0.0
    return shape_points(shape), 0.0


def _body_levers(model: pin.Model, geometry: Any) -> np.ndarray:
    """Each body's levers (m), (G, nv): its bounding ball's, the radius on every revolute joint."""
    m = model.copy()
    frames = []
    for g, (joint, placement) in enumerate(zip(geometry.joints, geometry.placements, strict=True)):
        centre = placement * pin.SE3(np.eye(3), geometry.balls[g, :3])
        frame = pin.Frame(f"armguard_ball_{g}", int(joint), centre, pin.FrameType.OP_FRAME)
        frames.append(m.addFrame(frame, False))
    return lever_bounds(m, frames, radii=geometry.balls[:, 3])


def _shift(obstacle: Any, ta: float, tb: float) -> float:
    """How far any point of an obstacle moves from ``ta`` to ``tb`` (m), its motion monotone."""
    if isinstance(obstacle, Wall):
        return abs(obstacle.offset_at(tb) - obstacle.offset_at(ta))
    moved = float(np.linalg.norm(obstacle.center_at(tb) - obstacle.center_at(ta)))
    if getattr(obstacle, "turning", False):
        turn = obstacle.rotation_at(ta).T @ obstacle.rotation_at(tb)
        cosine = max(-1.0, min(1.0, 0.5 * (np.trace(turn) - 1.0)))
        moved += obstacle.bounding_radius * math.acos(cosine)
    return moved


class _Sample(NamedTuple):
    """One sample of a stop for the near pairs: where, when, distances, planes, body points."""

    s: float
    t: float
    d: np.ndarray
    normals: np.ndarray
    points: np.ndarray


class _Shapes:
    """The bodies' and obstacles' points (:func:`support_points`), stacked, and their levers.

    ``local`` (V, 3): every body's points in its geometry's frame, ``owner`` (V,) the body,
    ``span`` (G, 2) each body's rows; ``rho`` (G,) the radii; ``levers`` (G, nv); each obstacle's
    points and radius in its own frame (None for a wall, whose plane is its own).
    """

    def __init__(self, model: pin.Model, geometry: Any, obstacles, twins) -> None:
        points = [support_points(shape) for shape in geometry.shapes]
        sizes = np.array([len(p) for p, _ in points])
        ends = np.cumsum(sizes)
        self.span = np.column_stack([ends - sizes, ends]).astype(np.int64)
        self.rho = np.array([r for _, r in points])
        self.local = np.vstack([p for p, _ in points])
        self.owner = np.repeat(np.arange(len(points)), sizes).astype(np.int64)
        self.levers = _body_levers(model, geometry)
        self.walls = [isinstance(ob, Wall) for ob in obstacles]
        self.obstacles = [
            None if wall else support_points(twin[0])
            for wall, twin in zip(self.walls, twins, strict=True)
        ]
        self.normals = [
            np.asarray(ob.normal, float) if wall else None
            for ob, wall in zip(obstacles, self.walls, strict=True)
        ]

    def placed(self, R: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Every body's points in the world (m), (V, 3), its geometries placed at ``R``, ``p``."""
        out = np.empty_like(self.local)
        body_points(R, p, self.owner, self.local, out)
        return out

    def obstacle_low(self, j: int, twin: Any, n: np.ndarray, t: float) -> float:
        """Obstacle ``j``'s lowest ``n . y`` (m) at ``t`` (s)."""
        where = twin[1](t)
        if self.walls[j]:  # the solid n_w . y <= offset, n = -n_w: its lowest n . y is -offset
            return -float(self.normals[j] @ where.getTranslation())
        local, rho = self.obstacles[j]
        Y = local @ where.getRotation().T + where.getTranslation()
        return float((Y @ n).min()) - rho


class GeometryClearance:
    """The collision pairs' side of a stop check (the module docstring).

    Args:
        model: The model (its joints those of ``pairs``' robot).
        pairs: The collision pairs (:class:`~avoidance.collision.CollisionPairs`); their
            look-ahead witnesses are left out (a stop checks the shapes themselves).
        refinements: How many halvings an interval may take in all (``2**refinements``).
        hold: How long (s) the arm at rest after a stop is checked against moving obstacles.
        error: How much heavier than the model the plant may be (a fraction): each pair's
            approach over the stop is lengthened by it (:func:`~.kernels.robust`).

    Attributes:
        levers: Each pair's levers (m), (P, nv): a self pair's two bodies' added.
        moving: Whether an obstacle of a pair moves.
    """

    def __init__(
        self,
        model: pin.Model,
        pairs: Any,
        refinements: int = 6,
        hold: float = 0.25,
        error: float = 0.0,
    ) -> None:
        self.model, self.data, self.pairs = model, model.createData(), pairs
        self.geometry, self.request = pairs.geometry, pairs.request
        keep = np.flatnonzero(~pairs.ahead)
        self.first, self.second = pairs.first[keep], pairs.second[keep]
        self.own, self._keep = pairs.own[keep], keep
        self.shapes = _Shapes(model, self.geometry, pairs.obstacles, pairs.twins)
        bodies = self.shapes.levers
        other = np.where(self.own[:, None], bodies[self.second % len(bodies)], 0.0)
        self.levers = bodies[self.first] + other
        self.count, self.empty = len(keep), len(keep) == 0
        self.refinements, self.hold, self.error = refinements, hold, error
        self._twins = pairs.twins
        obstacle = ~self.own  # a pair's second is an obstacle (else a body)
        moves = np.array([*(bool(ob.moving) for ob in pairs.obstacles), False])
        walls = np.array([*self.shapes.walls, False])
        of = np.where(obstacle, self.second, len(moves) - 1)
        self._moves, self._wall = moves[of], walls[of]
        self.moving = bool(np.any(self._moves))
        self._results = [coal.DistanceResult() for _ in keep]
        span = self.shapes.span
        self._first_span = span[self.first]
        self._second_span = np.where(self.own[:, None], span[self.second % len(span)], -1)
        self._sags = np.zeros(len(span))

    # ------------------------------------------------------------------ distances
    def _placed(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pin.forwardKinematics(self.model, self.data, q)
        return self.geometry.placed(self.data)

    def balls(self, q: np.ndarray, t: float) -> np.ndarray:
        """Every pair's bounding balls' distance at ``q`` (rad), ``t`` (s): lower bounds, (P,)."""
        R, p = self._placed(q)
        centres = np.einsum("gij,gj->gi", R, self.geometry.balls[:, :3]) + p
        return self.pairs.ball_bounds(centres, t)[self._keep]

    def exact(self, q: np.ndarray, t: float, which: np.ndarray) -> np.ndarray:
        """Coal's distances (m) of the pairs ``which`` at ``q`` (rad) and ``t`` (s)."""
        return self._coal(*self._placed(q), t, which)[0]

    def _coal(self, R, p, t: float, which: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Coal's distances (m) and normals (from the body to the other) of the pairs ``which``.

        A wall's normal is its own (into the wall).
        """
        placed: dict[int, Any] = {}

        def at(g: int) -> Any:
            if g not in placed:
                placed[g] = coal.Transform3s(R[g], p[g])
            return placed[g]

        shapes = self.geometry.shapes
        out, normals = np.empty(len(which)), np.empty((len(which), 3))
        obstacles: dict[int, Any] = {}
        for n, k in enumerate(which):
            i, j = int(self.first[k]), int(self.second[k])
            if self.own[k]:
                other, where = shapes[j], at(j)
            else:
                if j not in obstacles:
                    obstacles[j] = self._twins[j][1](t)
                other, where = self._twins[j][0], obstacles[j]
            result = self._results[k]
            result.clear()
            out[n] = coal.distance(shapes[i], at(i), other, where, self.request, result)
            normals[n] = -self.shapes.normals[j] if self._wall[k] else result.normal
        return out, normals

    def _sample(self, path: JointPath, s: float, q, t: float, which) -> _Sample:
        """The near pairs ``which`` at ``s`` along the stop, at ``q`` (None: the path's), ``t``."""
        if q is None:
            q = path.state(self.model, s)[0]
        R, p = self._placed(q)
        d, normals = self._coal(R, p, t, which)
        return _Sample(s, t, d, normals, self.shapes.placed(R, p))

    def _shifts(self, which: np.ndarray, ta: float, tb: float) -> np.ndarray:
        """Each pair's obstacle displacement from ``ta`` to ``tb`` (m) (0 for a still one)."""
        out = np.zeros(len(which))
        moved: dict[int, float] = {}
        for n in np.flatnonzero(self._moves[which]):
            j = int(self.second[which[n]])
            if j not in moved:
                moved[j] = _shift(self.pairs.obstacles[j], ta, tb)
            out[n] = moved[j]
        return out

    def _between(self, path: JointPath, a: _Sample, b: _Sample, which) -> np.ndarray:
        """The pairs' lowest clearance between two samples (m), (len(which),): two planes."""
        origin = path.origin
        body_sags(
            path.starts,
            path.vel,
            path.acc,
            a.s + origin,
            b.s + origin,
            self.shapes.levers,
            self._sags,
        )
        first, second = self.first[which], self.second[which]
        sag, rho = self._sags, self.shapes.rho
        extra = sag[first] + rho[first] + self._shifts(which, a.t, b.t)
        own = self.own[which]
        extra[own] += sag[second[own]] + rho[second[own]]
        normals = np.stack([a.normals, b.normals], axis=1)
        low = np.zeros((len(which), 2))
        for n in np.flatnonzero(~own):
            j = int(second[n])
            for c, sample in enumerate((a, b)):
                low[n, c] = self.shapes.obstacle_low(j, self._twins[j], normals[n, c], sample.t)
        out = np.empty(len(which))
        spans = (self._first_span[which], self._second_span[which])
        plane_bounds(a.points, b.points, *spans, normals, low, extra, out)
        return out

    # ------------------------------------------------------------------ a stop
    def start(self, q: np.ndarray, t: float, reach: np.ndarray) -> np.ndarray:
        """The pairs' clearances at the stop's start (m), (P,): exact where they may matter.

        ``reach`` (P,): how far below its balls' distance a pair may still need coal (its
        travel over the stop and the floor): those pairs are computed exactly.
        """
        d = self.balls(q, t)
        near = np.flatnonzero(d <= reach)
        if len(near):
            d[near] = self.exact(q, t, near)
        return d

    def along(self, path: JointPath, s, Q, times, floor: float, d0=None, error=None) -> float:
        """The lowest clearance bound (m) over the samples ``s`` of ``path`` (configurations).

        ``s`` (K,): samples after the path's origin; ``Q`` (K, nq): the configurations there;
        ``times(s)``: their times (s). Stops at the first sample below ``floor``; halves an
        interval while its ends are above it. ``d0``: the pairs' clearances at the start (None:
        computed); ``error``: the model error to count (None: this side's own).
        """
        if self.empty:
            return np.inf
        return self._along(path, s, Q, times, floor, d0, error)

    def _along(self, path, s, Q, times, floor: float, d0, error) -> float:
        """:meth:`along`, the pairs there."""
        error = self.error if error is None else error
        s = np.asarray(s, dtype=float)
        t = times(s)
        steps = np.empty((len(s) - 1, self.count))
        interval_travels(path.starts, path.vel, path.acc, s + path.origin, self.levers, steps)
        total = steps.sum(axis=0)
        target = floor if np.isfinite(floor) else FIGURE
        if d0 is None:
            d0 = self.start(Q[0], float(t[0]), total + max(target, 0.0))
        lowest = d0 - (1.0 + error) * total
        if self.moving:  # and the obstacles' own travel over the stop
            moved = np.flatnonzero(self._moves)
            shifts = [self._shifts(moved, t[j], t[j + 1]) for j in range(len(t) - 1)]
            lowest[moved] -= np.sum(shifts, axis=0)
        which = np.flatnonzero(lowest < target)
        far = float(lowest[lowest >= target].min(initial=np.inf))
        if not len(which):
            return far
        return min(far, self._samples(path, s, Q, t, times, floor, which, error))

    def _samples(self, path, s, Q, t, times, floor, which, error) -> float:
        """:meth:`_along` for the pairs ``which`` that the start does not clear."""
        samples = []
        for j in range(len(s)):
            sample = self._sample(path, s[j], Q[j], float(t[j]), which)
            if samples:
                sample = sample._replace(d=_robust(sample.d, samples[0].d, error))
            if sample.d.min() < floor:
                return float(sample.d.min())
            samples.append(sample)
        start = samples[0].d
        low = float(min(x.d.min() for x in samples))
        budget = [2**self.refinements]
        for a, b in itertools.pairwise(samples):
            bound = _robust(self._between(path, a, b, which), start, error)
            for n in np.flatnonzero(bound < floor):
                one = (which[n : n + 1], start[n : n + 1])
                ends = (_pick(a, n), _pick(b, n))
                bound[n] = self._halved(path, *ends, times, floor, *one, budget, error)
                if bound[n] < floor:
                    return float(bound[n])
            low = min(low, float(bound.min()))
        return low

    def _halved(self, path, a, b, times, floor, which, start, budget, error) -> float:
        """The lowest bound between samples ``a`` and ``b`` for one pair, halved in budget.

        ``start``: the pair's clearance where the stop starts; ``budget``: halvings left.
        """
        if budget[0] <= 0:
            return -np.inf
        budget[0] -= 1
        sm = 0.5 * (a.s + b.s)
        m = self._sample(path, sm, None, float(times(np.array([sm]))[0]), which)
        m = m._replace(d=_robust(m.d, start, error))
        if m.d[0] < floor:
            return float(m.d[0])
        low = float(m.d[0])
        for x, y in ((a, m), (m, b)):
            bound = float(_robust(self._between(path, x, y, which), start, error)[0])
            if bound < floor:
                bound = self._halved(path, x, y, times, floor, which, start, budget, error)
                if bound < floor:
                    return bound
            low = min(low, bound)
        return low

    def at_rest(self, q: np.ndarray, t_end: float) -> float:
        """Moving obstacles against the arm at rest at ``q`` (rad) from ``t_end`` for ``hold`` s."""
        if not self.moving or self.hold <= 0.0:
            return np.inf
        moving = np.flatnonzero(self._moves)
        t = t_end + self.hold * np.linspace(0.0, 1.0, 9)
        moved = np.array([self._shifts(moving, t[j], t[j + 1]) for j in range(len(t) - 1)])
        far = self.balls(q, t_end)[moving] - moved.sum(axis=0)  # the balls, less all it moves
        near = far < FIGURE
        low = float(far[~near].min(initial=np.inf))
        if np.any(near):
            which, moved = moving[near], moved[:, near]
            R, p = self._placed(q)  # the arm at rest: placed once, the obstacle at each time
            D = np.array([self._coal(R, p, float(x), which)[0] for x in t])
            low = min(low, float(np.minimum(D.min(), (0.5 * (D[:-1] + D[1:] - moved)).min())))
        return low

    def now(self, q: np.ndarray, t: float) -> float:
        """The lowest clearance at ``q`` (rad) and ``t`` (s) (m): coal for every pair."""
        if self.empty:
            return np.inf
        return float(self.exact(q, t, np.arange(self.count)).min())


def _pick(sample: _Sample, n: int) -> _Sample:
    """One pair's part of a sample (its distance and normal; the points are the bodies')."""
    return sample._replace(d=sample.d[n : n + 1], normals=sample.normals[n : n + 1])


def _robust(d: np.ndarray, start: np.ndarray, error: float) -> np.ndarray:
    """:func:`~.kernels.robust` of each pair's clearance ``d`` from its ``start``."""
    return d - error * np.maximum(start - d, 0.0) if error else d
