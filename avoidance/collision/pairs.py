"""The robot's own collision geometry against obstacles and itself, through coal.

:class:`CollisionPairs` takes the robot's collision geometry from its URDF (every geometry, or
those named), the obstacles, and optionally the self-collision pairs, and gives each pair's
:class:`Contact` (signed distance, witness points, normal) and the terms the second-order rows
need: the distance's Jacobian ``-n . (J_a - J_b)`` at the witness points, ``d_dot`` and
``d_ddot0`` (``d_ddot`` at zero joint acceleration) from the witness points' velocities and
classical bias accelerations, the obstacles' motion included.

- **Meshes** are used through their convex hulls, which coal builds from the mesh
  (``BVHModel.buildConvexHull``); primitive shapes (boxes, cylinders, capsules, spheres) as they
  are. Obstacles become their coal twins (:func:`coal_twin`): a wall a half-space, a sphere, box,
  capsule or cylinder the same shape, a convex mesh its hull.
- **Broad phase**: every geometry has a bounding ball fixed to its link, and every solid
  obstacle one about its centre (walls and spheres are exact). A pair whose balls' distance
  exceeds ``reach`` is *far*: coal is not called, and the pair's terms are those of the balls
  (the closest points of the two balls), a lower bound of the true distance, so that a far
  pair's rows, if they come on, are conservative. The cost grows with the near pairs.
- **Look-ahead witnesses** (``look_ahead`` > 0): between polytopes the closest points jump when
  another vertex or edge becomes the closest (a hand turning over a table), and so does the
  distance's rate: a row at the closest points sees the far corner only when it is already
  the nearest. Each (geometry, obstacle) pair then has a second witness: the geometry's point that
  coal finds closest at the configuration ``look_ahead`` s ahead (at the current joint velocity,
  the obstacle moved too), taken back to the link's current pose and held against the obstacle
  as a point fixed to the link (its distance from the obstacle's own signed distance, at least
  the pair's): it keeps the geometry out too, and starts braking for the corner in time.
  A witness whose row is nearly parallel to its pair's (two witnesses on one flat face) is
  merged into it (the pair's row takes the tighter bound): two nearly parallel rows slow the
  solver down badly.
- **Self-collision**: the pairs of geometries on joints that are neither the same nor parent and
  child, and not in contact at the home configuration (``pinocchio.neutral``); where the robot
  ships an SRDF (its collision model comes with pairs, as example-robot-data's Panda and UR5
  do), only the pairs of links its SRDF leaves enabled (the Panda: 9 link pairs of the 20;
  :attr:`CollisionPairs.self_source` says which).

``d_ddot0`` is the witness points' bias acceleration along the normal; it leaves out the
witness points' sliding over curved surfaces (zero where a face meets a face or a vertex a
face), so it is exact for flat contacts and first-order elsewhere; ``d_dot`` and the Jacobian
are exact (tested against finite differences of coal's distance).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from avoidance.collision.kernels import witness_rows
from avoidance.collision.robot_geometry import RobotGeometry, self_collision_pairs
from avoidance.collision.selection import (
    joint_supports,
)
from avoidance.collision.twins import (
    coal_twin,
    obstacle_motion,
)
from avoidance.geometry import Obstacle
from avoidance.shapes import ConvexSolid

__all__ = ["COAL_TOLERANCE", "CollisionPairs", "Contact", "PairTerms"]

#: coal's GJK and EPA tolerance (m): its default, 1e-6, is too coarse for the rates' finite
#: differences and for rows that hold a safety distance to 0.05 mm.
COAL_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Contact:
    """One pair's closest points.

    Attributes:
        distance: Signed distance (m; negative: penetration depth).
        point_a: Witness point on the robot geometry ``a`` (m, world), (3,).
        point_b: Witness point on ``b`` (an obstacle or another robot geometry) (m, world).
        normal: Unit normal from ``a`` to ``b`` (world), (3,).
        a: The robot geometry's name.
        b: The obstacle's or the other geometry's name.
        near: Whether coal computed it (else the bounding balls' lower bound was used).
    """

    distance: float
    point_a: np.ndarray
    point_b: np.ndarray
    normal: np.ndarray
    a: str
    b: str
    near: bool


@dataclass(frozen=True)
class PairTerms:
    """Every pair's row terms at one state (P pairs, nv joints).

    Attributes:
        d: Signed distances (m), (P,).
        rows: ``dd/dq`` (m/rad), (P, nv).
        d_dot: Distance rates (m/s), (P,).
        d_ddot0: Distance accelerations at zero joint acceleration (m/s^2), (P,).
        normals: Unit normals from ``a`` to ``b``, (P, 3).
        points: Witness points on ``a`` and ``b`` (m, world), (P, 2, 3).
        near: Whether coal computed the pair (else its bounding balls' lower bound), (P,).
        merge: The pairs whose row is nearly another's (a look-ahead witness's and its pair's
            before it, or two capsules' of one body): the controller gives that pair's row the
            tighter of the two bounds (this one's times ``scale``) and leaves this row off, (k,).
        scale: The ratio of the two rows' norms, (k,).
        into: The pair each merges into, (k,); None: the pair before it.
    """

    d: np.ndarray
    rows: np.ndarray
    d_dot: np.ndarray
    d_ddot0: np.ndarray
    normals: np.ndarray
    points: np.ndarray
    near: np.ndarray
    merge: np.ndarray
    scale: np.ndarray
    into: np.ndarray | None = None


class CollisionPairs:
    """The robot's collision geometry against ``obstacles`` (and itself), through coal.

    Args:
        robot: The arm (its ``collision_model`` is read; its model gives the kinematics).
        obstacles: The obstacles.
        geometry: ``"collision"`` (every collision geometry) or a list of their names.
        self_collision: Add the self-collision pairs (see the module docstring).
        reach: The broad phase's distance (m): pairs whose bounding balls are farther apart use
            the balls' terms (see the module docstring).
        look_ahead: A time (s); > 0 gives every (geometry, obstacle) pair a second witness, the
            geometry's point that will be closest ``look_ahead`` from now at the current joint
            velocity (the obstacle moving too), held as a point fixed to the link, as a pair of
            its own (``"... (ahead)"``; see the module docstring).
        per_link: One convex hull of all of a link's geometries (the Panda's hand and its eight
            finger boxes are one hull); False: each geometry on its own.

    Raises:
        InvalidParameter: no collision model, an unknown geometry name, or a bad obstacle.
    """

    def __init__(
        self,
        robot: Any,
        obstacles: Sequence[Obstacle],
        geometry: str | Sequence[str] = "collision",
        *,
        self_collision: bool = False,
        reach: float = 0.3,
        look_ahead: float = 0.0,
        per_link: bool = True,
    ) -> None:
        self.robot, self.model = robot, robot.model
        self.data = self.model.createData()
        self.obstacles = tuple(obstacles)
        self.reach, self.look_ahead = float(reach), float(look_ahead)
        self._ahead_data = self.model.createData()
        self.geometry = RobotGeometry(robot, geometry, per_link)
        g = self.geometry
        self.names, self.joints, self.shapes, self.balls = g.names, g.joints, g.shapes, g.balls
        self.placements = g.placements  # in the parent joint's frame
        self.twins = [coal_twin(ob) for ob in self.obstacles]
        self.support = joint_supports(self.model)
        self.request = coal.DistanceRequest()
        self.request.gjk_tolerance = self.request.epa_tolerance = COAL_TOLERANCE
        moving = [i for i in range(len(self.names)) if self.joints[i] != 0]  # not the fixed base
        kinds = (NOW, AHEAD) if self.look_ahead > 0.0 else (NOW,)
        obstacles = range(len(self.obstacles))
        self.pairs = [(i, j, kind) for i in moving for j in obstacles for kind in kinds]
        if self_collision:
            own, self.self_source = self_collision_pairs(robot, self.geometry, self.request)
            self.pairs += [(i, k, SELF) for i, k in own]
        self._results = [coal.DistanceResult() for _ in self.pairs]
        index = np.array(self.pairs, dtype=int).reshape(-1, 3)
        self.first, self.second, self.kind = index[:, 0], index[:, 1], index[:, 2]
        self.own, self.ahead = self.kind == SELF, self.kind == AHEAD
        other = np.where(self.own, self.joints[self.second % max(len(self.joints), 1)], 0)
        witness_joints = np.column_stack([self.joints[self.first], other])
        self.witness_support = self.support[witness_joints].astype(np.bool_)  # (P, 2, nv)
        against = [np.flatnonzero(~self.own & (self.second == j)) for j in range(len(obstacles))]
        self._per_obstacle = [(rows, self.first[rows]) for rows in against]  # pairs, geometries
        mine = np.flatnonzero(self.own)
        self._self_rows = (mine, self.first[mine], self.second[mine])
        self._obstacle_velocity = np.zeros((len(self.pairs), 3))
        self._obstacle_acceleration = np.zeros((len(self.pairs), 3))
        self._partner = np.flatnonzero(self.ahead)  # the look-ahead witnesses (after their pair)

    @property
    def count(self) -> int:
        """The number of pairs (a look-ahead witness is a pair of its own)."""
        return len(self.pairs)

    def labels(self) -> list[str]:
        """Each pair's label, ``"a | b"``."""
        out = []
        for i, j, kind in self.pairs:
            other = self.names[j] if kind == SELF else self.obstacles[j].name
            out.append(f"{self.names[i]} | {other}" + (" (ahead)" if kind == AHEAD else ""))
        return out

    #: Where the self-collision pairs come from: ``"srdf"``, ``"neutral"`` (the module
    #: docstring), or None without them.
    self_source: str | None = None

    def contacts(self, q: Any, t: float = 0.0) -> tuple[Contact, ...]:
        """Every pair's :class:`Contact` at configuration ``q`` (rad) and time ``t`` (s)."""
        return contacts_of(self.terms(q, np.zeros(self.model.nv), t), self.labels())

    def terms(self, q: Any, v: Any, t: float = 0.0, data: Any = None) -> PairTerms:
        """Every pair's row terms at ``(q, v)`` (rad, rad/s) and time ``t`` (s).

        ``data``: a ``pinocchio.Data`` of the robot's model on which
        ``computeJointJacobiansTimeVariation(model, data, q, v)`` has just run (a control tick's
        own); None: that is done here.
        """
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        model = self.model
        if data is None:
            data = self.data
            pin.computeJointJacobiansTimeVariation(model, data, q, v)  # placements, J and dJ
        self._now = data
        R, p = self.geometry.placed(data)
        centres = np.einsum("gij,gj->gi", R, self.balls[:, :3]) + p
        d, normals, points = self._broad_phase(centres, t)
        near = d <= self.reach
        if np.any(near & ~self.ahead):
            placed = [coal.Transform3s(R[g], p[g]) for g in range(len(R))]
            obstacles = [twin[1](t) for twin in self.twins]
            for k in np.flatnonzero(near & ~self.ahead):
                d[k], normals[k], points[k] = self._narrow_phase(int(k), placed, obstacles)
        if np.any(near & self.ahead):
            self._ahead(np.flatnonzero(near & self.ahead), q, v, t, (R, p), (d, normals, points))
        rows, d_dot, d_ddot = self._rows(normals, points, v, t)
        merge, scale = self._parallel(rows)
        return PairTerms(d, rows, d_dot, d_ddot, normals, points, near, merge, scale)

    def _parallel(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The look-ahead witnesses whose row is nearly their pair's, and the rows' norm ratios.

        Two witnesses on one flat face give nearly parallel rows, which slow the solver down
        badly: such a witness's bound is merged into its pair's row (see :class:`PairTerms`).
        """
        if not len(self._partner):
            return self._partner, np.ones(0)
        now, ahead = rows[self._partner - 1], rows[self._partner]
        n_now, n_ahead = np.linalg.norm(now, axis=1), np.linalg.norm(ahead, axis=1)
        norms = n_now * n_ahead
        cosine = np.einsum("ij,ij->i", now, ahead) / np.where(norms > 0.0, norms, 1.0)
        close = cosine > PARALLEL
        return self._partner[close], (n_now / np.where(n_ahead > 0.0, n_ahead, 1.0))[close]

    def _ahead(self, pairs: np.ndarray, q, v, t: float, now: tuple, out: tuple) -> None:
        """The look-ahead pairs' distances, normals and witness points, into ``out``.

        Coal's witness on the geometry ``look_ahead`` s from now, taken back to the link's
        current pose and held against the obstacle as a point.
        """
        T, (R, p), (d, normals, points) = self.look_ahead, now, out
        ahead = pin.integrate(self.model, q, v * T)
        pin.forwardKinematics(self.model, self._ahead_data, ahead)
        R2, p2 = self.geometry.placed(self._ahead_data)
        placed = [coal.Transform3s(R2[g], p2[g]) for g in range(len(R2))]
        obstacles = [twin[1](t + T) for twin in self.twins]
        for k in pairs:
            i = int(self.first[k])
            _, _, witness = self._narrow_phase(int(k), placed, obstacles)
            local = R2[i].T @ (np.asarray(witness[0]) - p2[i])
            points[k, 0] = R[i] @ local + p[i]  # the same material point, now
        for j, ob in enumerate(self.obstacles):  # each obstacle's points at once
            mine = pairs[self.second[pairs] == j]
            if len(mine):
                w = points[mine, 0]
                zero = np.zeros_like(w)
                dist, g, _, _ = ob.distance_terms_many(w, zero, zero, t, np.zeros(len(w)))
                d[mine], normals[mine], points[mine, 1] = dist, -g, w - dist[:, None] * g

    def ball_bounds(self, centres: np.ndarray, t: float) -> np.ndarray:
        """Every pair's bounding balls' distance (m), (P,): a lower bound of its own.

        ``centres`` (G, 3): the geometries' balls' centres in the world (m); ``t`` (s).
        """
        return self._broad_phase(centres, t)[0]

    def _broad_phase(self, centres: np.ndarray, t: float):
        """Every pair's bounding balls: distances, normals and closest points.

        Returns ``(d, normals, points)``: (P,) (m), (P, 3), (P, 2, 3) (m, world); ``d`` is a lower
        bound of the pair's own distance.
        """
        r, P = self.balls[:, 3], len(self.pairs)
        d, normals, points = np.empty(P), np.empty((P, 3)), np.empty((P, 2, 3))
        for ob, (rows, geoms) in zip(self.obstacles, self._per_obstacle, strict=True):
            ra, c = r[geoms], centres[geoms]
            if isinstance(ob, ConvexSolid):  # ball to ball: a solid's own distance costs more
                o, ro = ob.center_at(t), ob.bounding_radius
                gap = np.linalg.norm(o - c, axis=1)
                u = (o - c) / np.where(gap > 1e-12, gap, 1.0)[:, None]
                d[rows], normals[rows] = gap - ra - ro, u
                points[rows, 0], points[rows, 1] = c + ra[:, None] * u, o - ro * u
                continue
            dist, grad = ob.distance_field(c[None], np.array([t]))
            ga = grad[0]
            d[rows] = dist[0] - ra
            normals[rows] = -ga
            points[rows, 0] = c - ra[:, None] * ga
            points[rows, 1] = c - dist[0][:, None] * ga
        rows, ia, ib = self._self_rows
        if len(rows):
            ca, cb = centres[ia], centres[ib]
            gap = np.linalg.norm(cb - ca, axis=1)
            u = (cb - ca) / np.where(gap > 1e-12, gap, 1.0)[:, None]
            d[rows] = gap - r[ia] - r[ib]
            normals[rows] = u
            points[rows, 0] = ca + r[ia, None] * u
            points[rows, 1] = cb - r[ib, None] * u
        return d, normals, points

    def _narrow_phase(self, p: int, placed: list, obstacles: list):
        """Pair ``p``'s distance, normal and witness points from coal.

        ``placed``: the geometries' coal placements; ``obstacles``: the obstacles'.
        """
        i, j = int(self.first[p]), int(self.second[p])
        if self.own[p]:
            shape, where = self.shapes[j], placed[j]
        else:
            shape, where = self.twins[j][0], obstacles[j]
        result = self._results[p]
        result.clear()
        dist = coal.distance(self.shapes[i], placed[i], shape, where, self.request, result)
        points = (result.getNearestPoint1(), result.getNearestPoint2())
        return dist, result.normal, points

    def _rows(self, normals, points, v, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every pair's ``dd/dq`` row, ``d_dot`` and ``d_ddot0`` from its witness points.

        ``d`` grows as ``a`` moves against the normal ``n`` (from ``a`` to ``b``):
        ``dd/dq = -n . (J_a - J_b)``, and likewise for the rates (:func:`witness_rows`).
        """
        velocity, acceleration = self._obstacle_velocity, self._obstacle_acceleration
        for ob, (pairs, _) in zip(self.obstacles, self._per_obstacle, strict=True):
            if getattr(ob, "turning", False):  # each witness its own way
                velocity[pairs], acceleration[pairs] = ob.point_motion(points[pairs, 1], t)
            elif ob.moving:  # an obstacle's witness moves with the obstacle
                velocity[pairs], acceleration[pairs] = obstacle_motion(ob, t)
        P = len(self.pairs)
        rows, d_dot, d_ddot = np.empty((P, self.model.nv)), *np.empty((2, P))
        J6, dJ6 = self._now.J, self._now.dJ
        args = (normals, points, self.witness_support, velocity, acceleration)
        witness_rows(J6, dJ6, v, *args, rows, d_dot, d_ddot)
        return rows, d_dot, d_ddot


def contacts_of(terms: PairTerms, labels: Sequence[str]) -> tuple[Contact, ...]:
    """Each pair's :class:`Contact` from its terms and its label ``"a | b"``."""
    return tuple(
        Contact(
            float(terms.d[p]),
            terms.points[p, 0].copy(),
            terms.points[p, 1].copy(),
            terms.normals[p].copy(),
            *labels[p].split(" | "),
            bool(terms.near[p]),
        )
        for p in range(len(labels))
    )


#: The kinds of pair: a geometry and an obstacle; the same with the look-ahead witness; two
#: geometries of the robot.
NOW, AHEAD, SELF = 0, 1, 2
#: A look-ahead witness whose row is this parallel to its pair's (cosine) is merged into it.
PARALLEL = 0.95
