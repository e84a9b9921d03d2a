"""The robot's bodies as capsules against obstacles and itself: the fast collision pairs.

:class:`CapsulePairs` is :class:`~avoidance.collision.CollisionPairs` with every body's collision
geometry replaced by one capsule that holds it
(:func:`~avoidance.collision.capsules.link_capsules`), and the same
:class:`~avoidance.collision.PairTerms` out, so a controller takes either
(``geometry="capsules"``).

- **Distances** from compiled kernels (:mod:`~avoidance.collision.capsule_kernels`): walls, balls,
  capsules, boxes and cylinders in closed form or a one-dimensional convex search, every pair
  in one call; a convex mesh obstacle through coal (its capsule a ``coal.Capsule``).
- **Rows** from the witness point on the capsule's axis, a point fixed to its link:
  ``dd/dq = -n . (J_a - J_b)`` is exact (the witness's sliding along the axis does not change
  the distance to first order), ``d_ddot0`` leaves out the obstacle's curvature and the
  witness's sliding (exact against flat faces), as the hulls' rows do.
- **No jumps between vertices.** Against a face, a capsule's closest point moves along its
  axis or rests at an end; the hulls' closest vertex jumps, which their look-ahead witnesses
  are there for. Capsules have none, so ``look_ahead`` is not taken.
- **Conservative.** The capsules hold the geometry (their volume 1.4-2.9 times the links'
  hulls on the Panda), so the geometry is at least as far as its capsule.
- **Self-collision pairs** are chosen as the hulls' are
  (:class:`~avoidance.collision.CollisionPairs`: bodies on joints neither the same nor parent and
  child, left enabled by the SRDF, apart at the home configuration), and, as MoveIt's setup
  assistant does, only those that touch in at least one of :data:`SELF_SAMPLES` random
  configurations (seeded): a pair that cannot touch but stays close (the UR5's first and third
  wrist links, 5-11 mm apart as capsules whatever the joints) would hold a safety distance it
  can never reach.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from avoidance.collision import capsule_kernels as ck
from avoidance.collision.capsules import LinkCapsule, link_capsules
from avoidance.collision.kernels import witness_rows
from avoidance.collision.pairs import COAL_TOLERANCE, PARALLEL, Contact, PairTerms, contacts_of
from avoidance.collision.selection import joint_supports, select_geometry, srdf_link_pairs
from avoidance.collision.twins import coal_twin, obstacle_motion, turning
from avoidance.geometry import Obstacle, Sphere, Wall
from avoidance.shapes import Box, Capsule, ConvexMesh, Cylinder
from robots.errors import InvalidParameter

__all__ = ["SELF_SAMPLES", "CapsulePairs", "obstacle_row"]


class CapsulePairs:
    """The robot's bodies as capsules against ``obstacles`` (and itself).

    Args:
        robot: The arm (its ``collision_model`` is read; its model gives the kinematics).
        obstacles: The obstacles.
        geometry: ``"collision"`` (every collision geometry) or a list of their names: the
            geometries the capsules hold (one capsule per body).
        self_collision: Add the self-collision pairs (see the module docstring).
        reach: The broad phase's distance (m): a solid whose bounding ball is farther from a
            capsule's takes the balls' terms.
        capsules: The capsules themselves (:class:`~avoidance.collision.capsules.LinkCapsule`),
            instead of fitting them to ``geometry``.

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
        capsules: Sequence[LinkCapsule] | None = None,
    ) -> None:
        self.robot, self.model = robot, robot.model
        self.data = self.model.createData()
        if capsules is None:
            capsules = link_capsules(robot, select_geometry(robot, geometry))
        self.capsules = tuple(capsules)
        self.names = [c.name for c in self.capsules]
        self.joints = np.array([c.joint for c in self.capsules], dtype=np.int64)
        self.local = np.array([[c.a, c.b] for c in self.capsules], dtype=float).reshape(-1, 2, 3)
        self.radii = np.array([c.radius for c in self.capsules], dtype=float)
        self.obstacles = tuple(obstacles)
        self.records = np.array([obstacle_row(ob) for ob in self.obstacles]).reshape(-1, ck.FIELDS)
        self.reach = float(reach)
        self._joint_list = sorted({int(j) for j in self.joints})
        self._capsule_joint = np.array(
            [self._joint_list.index(int(j)) for j in self.joints], dtype=np.int64
        )
        self.ends = np.zeros((len(self.capsules), 2, 3))
        self._H = np.tile(np.eye(4), (len(self._joint_list), 1, 1))
        moving = [i for i in range(len(self.capsules)) if self.joints[i] != 0]
        self.pairs = [(i, j, 0) for i in moving for j in range(len(self.obstacles))]
        self.self_source = None
        if self_collision:
            self.pairs += [(i, k, 1) for i, k in self._self_pairs()]
        index = np.array(self.pairs, dtype=np.int64).reshape(-1, 3)
        self.first, self.second = index[:, 0].copy(), index[:, 1].copy()
        self.own = index[:, 2] == 1
        support = joint_supports(self.model)
        other = np.where(self.own, self.joints[self.second % max(len(self.joints), 1)], 0)
        both = np.column_stack([self.joints[self.first], other])
        self.witness_support = support[both].astype(np.bool_)  # (P, 2, nv)
        P = len(self.pairs)
        self._normals, self._axis = np.zeros((P, 3)), np.zeros((P, 2, 3))
        self._near = np.zeros(P, dtype=np.bool_)
        # a row nearly parallel to an earlier one of its group is merged into it: the pairs of
        # one obstacle, or of one capsule with the bodies after it
        self.group = np.where(self.own, len(self.obstacles) + self.first, self.second)
        self._source, self._target = np.zeros(P, dtype=np.int64), np.zeros(P, dtype=np.int64)
        self._scale = np.ones(P)
        self._kept = np.zeros(P, dtype=np.bool_)
        self._work, self._knots = np.zeros((6, 3)), np.zeros(8)  # the kernels' scratch
        #: The last call's merged rows: ``(source, target, scale)`` (see ``PairTerms``).
        self.merged = (self._source[:0], self._target[:0], self._scale[:0])
        self._prepare_motion()
        self._prepare_meshes()

    @property
    def count(self) -> int:
        """The number of pairs."""
        return len(self.pairs)

    def labels(self) -> list[str]:
        """Each pair's label, ``"body | obstacle"`` or ``"body | body"``."""
        return [
            f"{self.names[i]} | {self.names[j] if own else self.obstacles[j].name}"
            for i, j, own in self.pairs
        ]

    def _self_pairs(self) -> list[tuple[int, int]]:
        """The self-collision pairs (the module docstring)."""
        parents = self.model.parents
        enabled = srdf_link_pairs(self.robot)
        self.self_source = "neutral" if enabled is None else "srdf"
        candidates = []
        for i in range(len(self.capsules)):
            for k in range(i + 1, len(self.capsules)):
                a, b = int(self.joints[i]), int(self.joints[k])
                if a == b or parents[a] == b or parents[b] == a:
                    continue
                if enabled is None or (min(a, b), max(a, b)) in enabled:
                    candidates.append((i, k))
        home = self._self_distances(candidates, [pin.neutral(self.model)])
        touch = self._self_distances(candidates, _samples(self.model, SELF_SAMPLES))
        return [pair for pair, h, m in zip(candidates, home, touch, strict=True) if h > 0 >= m]

    def _self_distances(self, pairs: list, configurations) -> np.ndarray:
        """Each pair's smallest capsule distance (m) over the configurations."""
        out = np.full(len(pairs), np.inf)
        p, q = np.zeros(3), np.zeros(3)
        for config in configurations:
            self._place(self.data, config)
            e = self.ends
            for n, (i, k) in enumerate(pairs):
                gap = ck._segments(e[i, 0], e[i, 1], e[k, 0], e[k, 1], p, q)
                out[n] = min(out[n], gap - self.radii[i] - self.radii[k])
        return out

    def _prepare_motion(self) -> None:
        """Which obstacles move, and their pairs' velocity and acceleration buffers."""
        P = len(self.pairs)
        self._moving = [j for j, ob in enumerate(self.obstacles) if ob.moving]
        self._pairs_of = [np.flatnonzero(~self.own & (self.second == j)) for j in self._moving]
        turns = set(turning(self.obstacles))
        moving = zip(self._moving, self._pairs_of, strict=True)
        self._turning = [(j, pairs) for j, pairs in moving if j in turns]
        self._velocity, self._acceleration = np.zeros((P, 3)), np.zeros((P, 3))

    def _prepare_meshes(self) -> None:
        """The pairs against convex meshes, which coal computes."""
        mesh = [j for j, ob in enumerate(self.obstacles) if isinstance(ob, ConvexMesh)]
        self._mesh_pairs = np.flatnonzero(~self.own & np.isin(self.second, mesh))
        self._twins = {j: coal_twin(self.obstacles[j]) for j in mesh}
        self._coal_capsules = [coal.Capsule(c.radius, max(c.length, 1e-9)) for c in self.capsules]
        self._request = coal.DistanceRequest()
        self._request.gjk_tolerance = self._request.epa_tolerance = COAL_TOLERANCE
        self._result = coal.DistanceResult()
        C = len(self.capsules)
        self._frames = (np.zeros((C, 3, 3)), np.zeros((C, 3)))

    def _place(self, data: Any, q: Any = None) -> None:
        """The capsules' ends in world axes from ``data.oMi`` (forward kinematics if ``q``)."""
        if q is not None:
            pin.forwardKinematics(self.model, data, q)
        oMi, H = data.oMi, self._H
        for k, j in enumerate(self._joint_list):
            if j:  # the base's (joint 0) stays the identity
                H[k] = oMi[j].homogeneous
        ck.place_ends(H, self._capsule_joint, self.local, self.ends)

    def _at_time(self, t: float) -> None:
        """The moving obstacles' rows, velocities and accelerations at ``t`` (s)."""
        for j, pairs in zip(self._moving, self._pairs_of, strict=True):
            ob, row = self.obstacles[j], self.records[j]
            if isinstance(ob, Wall):
                row[16] = ob.offset_at(t)
            elif getattr(ob, "turning", False):
                row[:] = obstacle_row(ob, t)
            else:  # a ball or a solid that translates: its centre alone
                row[1:4] = ob.center_at(t)
            self._velocity[pairs], self._acceleration[pairs] = obstacle_motion(ob, t)

    def _meshes(self, d, normals, axis, t: float) -> None:
        """The near pairs against convex meshes, from coal, into ``d``, ``normals``, ``axis``."""
        mine = self._mesh_pairs[self._near[self._mesh_pairs]]
        if not len(mine):
            return
        R, c = self._frames
        ck.capsule_frames(self.ends, R, c)
        for k in mine:
            i, j = int(self.first[k]), int(self.second[k])
            shape, placement = self._twins[j]
            self._result.clear()
            args = (self._coal_capsules[i], coal.Transform3s(R[i], c[i]), shape, placement(t))
            d[k] = coal.distance(*args, self._request, self._result)
            n = self._result.normal
            normals[k] = n
            axis[k, 0] = self._result.getNearestPoint1() - self.radii[i] * n
            axis[k, 1] = self._result.getNearestPoint2()

    def terms(self, q: Any, v: Any, t: float = 0.0, data: Any = None) -> PairTerms:
        """Every pair's row terms at ``(q, v)`` (rad, rad/s) and time ``t`` (s).

        ``data``: a ``pinocchio.Data`` of the robot's model on which
        ``computeJointJacobiansTimeVariation(model, data, q, v)`` has just run (a control tick's
        own); None: that is done here.
        """
        P, n = len(self.pairs), self.model.nv
        d, rows, d_dot, d_ddot = np.empty(P), np.empty((P, n)), np.empty(P), np.empty(P)
        self.fill(q, v, t, data, d, rows, d_dot, d_ddot)
        points = self._axis.copy()  # the witnesses on the surfaces
        points[:, 0] += self.radii[self.first, None] * self._normals
        mine = self.own
        points[mine, 1] -= self.radii[self.second[mine], None] * self._normals[mine]
        near = self._near.copy()
        source, target, scale = (x.copy() for x in self.merged)
        normals = self._normals.copy()
        return PairTerms(d, rows, d_dot, d_ddot, normals, points, near, source, scale, target)

    def fill(self, q: Any, v: Any, t: float, data: Any, d, rows, d_dot, d_ddot) -> None:
        """:meth:`terms`' distances, rows and rates into the given arrays, (P,) and (P, nv).

        What the control tick calls: nothing is allocated. The normals, the witness points on
        the axes and which pairs were near stay in the object until the next call.
        """
        v = np.asarray(v, dtype=float)
        if data is None:
            data = self.data
            pin.computeJointJacobiansTimeVariation(self.model, data, np.asarray(q, float), v)
        self._place(data)
        if self._moving:
            self._at_time(t)
        normals, axis = self._normals, self._axis
        args = (self.ends, self.radii, self.first, self.second, self.own, self.records, self.reach)
        ck.capsule_pairs(*args, d, normals, axis, self._near, self._work, self._knots)
        if len(self._mesh_pairs):
            self._meshes(d, normals, axis, t)
        for j, pairs in self._turning:  # their witnesses each move their own way
            motion = self.obstacles[j].point_motion(axis[pairs, 1], t)
            self._velocity[pairs], self._acceleration[pairs] = motion
        motion = (self.witness_support, self._velocity, self._acceleration)
        witness_rows(data.J, data.dJ, v, normals, axis, *motion, rows, d_dot, d_ddot)
        merged = (self._source, self._target, self._scale)
        m = ck.parallel_rows(rows, d, self.reach, self.group, PARALLEL, *merged, self._kept)
        self.merged = (self._source[:m], self._target[:m], self._scale[:m])

    def contacts(self, q: Any, t: float = 0.0) -> tuple[Contact, ...]:
        """Every pair's :class:`~avoidance.collision.Contact` at ``q`` (rad) and ``t`` (s)."""
        return contacts_of(self.terms(q, np.zeros(self.model.nv), t), self.labels())


#: Random configurations in which a self-collision pair must touch once to be kept.
SELF_SAMPLES = 3000


def _samples(model: Any, count: int) -> np.ndarray:
    """``count`` configurations drawn uniformly within the joint limits (seeded).

    A joint without limits is drawn in [-pi, pi]; a model whose configuration is not its
    joints' angles (``nq != nv``: continuous joints, a free flyer) through Pinocchio's own
    sampler, seeded.
    """
    lo, hi = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
    bounded = (np.abs(lo) < 1e3) & (np.abs(hi) < 1e3)
    lo, hi = np.where(bounded, lo, -np.pi), np.where(bounded, hi, np.pi)
    if model.nq == model.nv:
        return np.random.default_rng(0).uniform(lo, hi, size=(count, model.nq))
    pin.seed(0)
    return np.array([pin.randomConfiguration(model, lo, hi) for _ in range(count)])


def _z_along(u: np.ndarray) -> np.ndarray:
    """A rotation whose third column is along ``u`` (the identity for a zero ``u``)."""
    norm = float(np.linalg.norm(u))
    if norm < 1e-12:
        return np.eye(3)
    u = u / norm
    x = np.cross(u, (1.0, 0.0, 0.0) if abs(u[0]) < 0.9 else (0.0, 1.0, 0.0))
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(u, x), u])


def obstacle_row(ob: Obstacle, t: float = 0.0) -> np.ndarray:
    """The obstacle as the kernels' row at ``t`` (s) (:mod:`~avoidance.collision.capsule_kernels`).

    Raises:
        InvalidParameter: an obstacle of another kind.
    """
    row = np.zeros(ck.FIELDS)
    row[4:13] = np.eye(3).ravel()
    if isinstance(ob, Wall):
        row[0], row[1:4], row[16] = ck.WALL, ob.normal, ob.offset_at(t)
        return row
    if isinstance(ob, Sphere):
        row[0], row[1:4], row[16] = ck.SPHERE, ob.center_at(t), ob.radius
        row[18] = ob.radius
        return row
    kinds = {Box: ck.BOX, Capsule: ck.CAPSULE, Cylinder: ck.CYLINDER, ConvexMesh: ck.MESH}
    kind = next((k for cls, k in kinds.items() if isinstance(ob, cls)), None)
    if kind is None:
        raise InvalidParameter(
            "obstacle", ob, "a Wall, Sphere, Box, Capsule, Cylinder or ConvexMesh"
        )
    row[0], row[1:4], row[18] = kind, ob.center_at(t), ob.bounding_radius
    R = ob.rotation_at(t)
    if isinstance(ob, Box):
        row[4:13], row[13:16] = R.ravel(), ob.half_extents
    elif isinstance(ob, Capsule):  # its body axes are the world's at t = 0
        row[4:13], row[16], row[17] = (R @ _z_along(ob.axis)).ravel(), ob.radius, ob.half_length
    elif isinstance(ob, Cylinder):
        row[4:13], row[16], row[17] = R.ravel(), ob.radius, ob.half_length
    return row
