"""The arm's collision geometry in the look-ahead plan: its nearest pairs in fixed rows.

The tick (:class:`~controllers.SingleStepAvoidance`) holds every collision pair by its hard rows.
The plan (:class:`~controllers.online.horizon.qp.HorizonAvoidance`) sees the geometry too, so
that the arm it plans is one the tick can follow: every body held by its capsule
(:class:`~avoidance.collision.CapsulePairs`: smooth distances, which the plan's linearisation
about its last plan needs, at a microsecond a pair), but only the ``slots`` pairs nearest over
the horizon get rows, at every knot and now. :class:`~controllers.LocalAvoidance` puts them in
its plan when its tick holds the same capsules (a tick that holds the hulls lets them nearer
than the capsules, and the plan cannot be kept); where OSQP stalls on these rows, DAQP solves
the same QP (:mod:`~controllers.online.horizon.qp`). Each slot is a
dense row over the joints, so the plan's sparsity is the same whichever pair fills it: the
QP's size stays fixed and its factorisation's pattern too.

The slots take groups, not pairs: a pair whose row the tick's own rule merges into a nearly
parallel row of its body (:func:`~avoidance.collision.capsule_kernels.parallel_rows`, the hand
and a finger over one face) is in that row's group, and at every knot the group's slot holds
its nearest member's distance and row (nearly parallel rows side by side stall OSQP: the
fingers and the hand over a box made the plan hit its 4,000-iteration cap). Per plan, the
groups nearest now or at a knot get the slots. A slot nearer than the safety distance now (a
capsule holds more than the hull the tick may hold) is held where it is, not pushed out: the
plan would otherwise ask what the torques cannot give, and fail.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import pinocchio as pin

from avoidance.collision import CapsulePairs
from avoidance.geometry import Obstacle
from avoidance.terms import formulas
from avoidance.terms.pairs import KnotPairs, PairTerms
from controllers.online.settings import LocalSettings
from controllers.online.setup import Setup
from robots.errors import InvalidParameter

__all__ = ["PlanGeometry", "with_plan_geometry"]


class PlanGeometry:
    """The plan's collision-geometry slots (the module docstring).

    Args:
        robot: The arm (its collision model).
        obstacles: The obstacles.
        geometry: ``"collision"``, ``"capsules"`` or a list of the URDF's geometry names.
        self_collision: The self pairs too.
        slots: How many pair groups get rows in the plan (at most the number of pairs).
        knots: The plan's knots ``N``.
        capsules: The capsules, when the tick has them already (no second fit).

    Attributes:
        count: The slots (rows per knot).
        chosen: The groups (their kept pairs) in the slots for the last plan.
    """

    def __init__(
        self,
        robot: Any,
        obstacles: Sequence[Obstacle],
        geometry: Any,
        self_collision: bool,
        slots: int,
        knots: int,
        capsules: Any = None,
    ) -> None:
        names = "collision" if isinstance(geometry, str) else geometry
        self.pairs = CapsulePairs(
            robot, obstacles, names, self_collision=self_collision, capsules=capsules
        )
        self.pairs.reach = np.inf  # every pair exact: the choice needs its distance
        self.model, P, n = robot.model, self.pairs.count, robot.nv
        self.count = min(int(slots), P)
        self.d = np.zeros((knots + 1, P))
        self.rows = np.zeros((knots + 1, P, n))
        self.d_dot, self.d_ddot = np.zeros(P), np.zeros(P)
        self._scratch = (np.zeros(P), np.zeros(P))
        self._zero = np.zeros(n)
        self.chosen = np.arange(self.count)
        self._merged = tuple(x.copy() for x in self.pairs.merged)
        self._member, self._columns = np.zeros((knots + 1, 0), dtype=np.int64), self.chosen

    def labels(self) -> list[str]:
        """The slots' labels (their pairs change from plan to plan)."""
        return [f"geometry slot {k + 1}" for k in range(self.count)]

    def at(self, k: int, q: np.ndarray, v: np.ndarray, t: float, data: Any) -> None:
        """Every pair's distance and row at knot ``k`` (0: now, with the rates).

        ``data`` has the joint placements and Jacobians at ``q`` (``computeJointJacobians``);
        at ``k = 0`` their time variation is computed here, at ``(q, v)``.
        """
        if k == 0:
            pin.computeJointJacobiansTimeVariation(self.model, data, q, v)
            args = (self.d[0], self.rows[0], self.d_dot, self.d_ddot)
            self.pairs.fill(q, v, t, data, *args)
            self._merged = tuple(x.copy() for x in self.pairs.merged)  # the groups: now
            return
        self.pairs.fill(q, self._zero, t, data, self.d[k], self.rows[k], *self._scratch)

    def choose(self) -> np.ndarray:
        """The slots' groups (their kept pairs), nearest over the horizon first: (count,)."""
        source, target, _ = self._merged
        group = np.arange(self.d.shape[1])
        group[source] = target
        # per knot, each group's nearest member: sorted by group, then distance
        order = np.lexsort((self.d, np.broadcast_to(group, self.d.shape)), axis=-1)
        first = np.ones(self.d.shape, dtype=bool)
        first[:, 1:] = group[order[:, 1:]] != group[order[:, :-1]]
        heads = order[first].reshape(len(self.d), -1)  # (N+1, groups): the nearest members
        kept = group[heads[0]]  # the groups, in the heads' column order
        self._member = heads
        nearest = np.take_along_axis(self.d, heads, axis=1).min(axis=0)
        columns = np.sort(np.argsort(nearest, kind="stable")[: self.count])
        self._columns = columns
        self.chosen = kept[columns]
        return self.chosen

    def joined(
        self,
        pairs: PairTerms,
        knots: KnotPairs,
        displacements: np.ndarray,
        *,
        safety: float,
        activation: float,
        look_ahead: float,
    ) -> tuple[PairTerms, KnotPairs]:
        """The points' pairs now and at the knots with the slots' after them.

        Args:
            pairs: The points' pairs now.
            knots: The points' knot pairs.
            displacements: The plan's joint displacements at the knots (rad), (N, nv).
            safety: ``d_s`` (m).
            activation: A row is on when its pair is nearer than this (m) (now: with
                ``look_ahead`` (s) of its rate, as the points').
            look_ahead: See ``activation``.
        """
        self.choose()
        members = self._member[:, self._columns]  # (N+1, used): each slot's pair per knot
        c, k = members[0], np.arange(len(members))[:, None]
        d0, rate, acc, rows0 = self.d[0, c], self.d_dot[c], self.d_ddot[c], self.rows[0, c]
        near = formulas.approach_distance(d0, rate, look_ahead, 0.0) < activation
        d, rows = self.d[k, members][1:], self.rows[k, members][1:]
        if len(c) < self.count:  # fewer groups than slots: the others stay off
            d0, rate, acc, rows0, near, d, rows = _padded(
                self.count, d0, rate, acc, rows0, near, d, rows
            )
        now = PairTerms(
            np.concatenate([pairs.d, d0]),
            np.concatenate([pairs.d_dot, rate]),
            np.concatenate([pairs.d_ddot0, acc]),
            np.concatenate([pairs.rows, rows0]),
            np.concatenate([pairs.near, near]),
        )
        # a slot already nearer than d_s (the capsules hold more than the tick's hulls) is held
        # where it is, not pushed out within a knot: that asks what the torques cannot give
        keep = np.minimum(safety, d0)[None, :]
        bound = keep - d + np.einsum("kpn,kn->kp", rows, displacements)
        on = (d < activation) | near[None]
        ahead = KnotPairs(
            np.concatenate([knots.d, d], axis=1),
            np.concatenate([knots.rows, rows], axis=1),
            np.concatenate([knots.bound, bound], axis=1),
            np.concatenate([knots.on, on], axis=1),
        )
        return now, ahead


def with_plan_geometry(
    setup: Setup, s: LocalSettings, geometry: Any, self_collision: bool, capsules: Any = None
) -> Setup:
    """``setup`` with the plan's geometry slots as its ``collision`` (the module docstring).

    Args:
        setup: The look-ahead QP's setup (without geometry).
        s: Its settings: ``plan_geometry_pairs`` slots (0: the plan sees the points only).
        geometry: ``"collision"``, ``"capsules"`` or a list of the URDF's geometry names; None:
            none.
        self_collision: The self pairs too.
        capsules: The bodies' capsules when they are fitted already (a tick's): no second fit.

    Raises:
        InvalidParameter: ``self_collision`` without ``geometry``.
    """
    if geometry is None:
        if self_collision:
            raise InvalidParameter("self_collision", self_collision, "False without geometry=")
        return setup
    if not s.plan_geometry_pairs:
        return setup
    slots = PlanGeometry(
        setup.robot,
        setup.obstacles,
        geometry,
        bool(self_collision),
        s.plan_geometry_pairs,
        s.horizon,
        capsules,
    )
    return replace(setup, collision=slots)


def _padded(count: int, d0, rate, acc, rows0, near, d, rows) -> tuple:
    """The slots' terms with the unused slots off: far (1 km), zero rows, never near."""
    extra = count - len(d0)

    def pad(x: np.ndarray, value: float, axis: int = 0) -> np.ndarray:
        shape = list(x.shape)
        shape[axis] = extra
        return np.concatenate([x, np.full(shape, value, dtype=x.dtype)], axis=axis)

    return (
        pad(d0, 1e3),
        pad(rate, 0.0),
        pad(acc, 0.0),
        pad(rows0, 0.0),
        pad(near, False),
        pad(d, 1e3, axis=1),
        pad(rows, 0.0, axis=1),
    )
