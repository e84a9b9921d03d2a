"""The (point, obstacle) pairs of a tick: one frozen record, computed once, read by every row.

Pairs are numbered point-major: pair ``i * o + j`` is point ``i`` and obstacle ``j`` of ``o``.
:class:`PairTerms` holds, for the state of the tick, every pair's distance, its rate, its
acceleration at zero joint acceleration and its row ``g J`` (the distance's gradient through the
point's Jacobian), and which pairs are near enough for their rows to be on; :func:`pair_terms`
computes it from the points' kinematics with the obstacles' own motion included.
:class:`KnotPairs` is the same for the knots of a horizon, linearised about the plan.
:class:`PairNames` turns a pair index into its label.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from avoidance.geometry import Obstacle, Point
from avoidance.terms import formulas
from avoidance.terms.braking import braking_scratch_shape

__all__ = ["Braking", "KnotPairs", "PairNames", "PairTerms", "knot_pairs", "pair_terms"]


@dataclass(frozen=True)
class PairNames:
    """The labels of the pairs: ``"tool, wall x = 0.3 m"``; then the collision geometry's.

    Attributes:
        points: The points' labels.
        obstacles: The obstacles' names.
        geometry: The labels of the collision-geometry pairs that follow the point pairs
            (:meth:`~avoidance.collision.CollisionPairs.labels`, ``"link | obstacle"``).
    """

    points: tuple[str, ...]
    obstacles: tuple[str, ...]
    geometry: tuple[str, ...] = ()

    @classmethod
    def of(
        cls, points: Sequence[Point], obstacles: Sequence[Obstacle], geometry: Sequence[str] = ()
    ) -> PairNames:
        """The names of ``points`` against ``obstacles``, then the ``geometry`` pairs' labels."""
        return cls(
            tuple(p.label for p in points), tuple(o.name for o in obstacles), tuple(geometry)
        )

    @property
    def count(self) -> int:
        """Number of pairs."""
        return len(self.points) * len(self.obstacles) + len(self.geometry)

    def label(self, pair: int) -> str:
        """The label of pair ``pair``."""
        first = len(self.points) * len(self.obstacles)
        if pair >= first:
            return self.geometry[pair - first]
        i, j = divmod(pair, max(len(self.obstacles), 1))
        return f"{self.points[i]}, {self.obstacles[j]}"


@dataclass(frozen=True)
class PairTerms:
    """Every pair at the tick's state (shapes (P,) and (P, nv), P = points x obstacles).

    Attributes:
        d: Signed distance, the point's radius off (m).
        d_dot: Its rate, with the obstacle's motion (m/s).
        d_ddot0: Its second derivative at zero joint acceleration (m/s^2).
        rows: ``g J``: the distance's gradient through the point's Jacobian (m/rad).
        near: Whether the pair's rows are on.
        braking: Each pair's braking deceleration from the torque limits (m/s^2), or None
            (every pair then has its row's own).
    """

    d: np.ndarray
    d_dot: np.ndarray
    d_ddot0: np.ndarray
    rows: np.ndarray
    near: np.ndarray
    braking: np.ndarray | None = None

    @property
    def nearest(self) -> float:
        """The smallest distance (m; inf without pairs)."""
        return float(self.d.min()) if self.d.size else np.inf


@dataclass(frozen=True)
class Braking:
    """What gives each pair its braking deceleration from the torque limits.

    See :func:`~avoidance.terms.formulas.braking_decelerations`.

    Attributes:
        M: The mass matrix at the tick's state (kg m^2), (nv, nv); its upper triangle is read.
        h: The bias torque (N m), (nv,).
        tau_min: The torque's lower limits (N m), (nv,).
        tau_max: Its upper limits (N m), (nv,).
        b_max: The largest deceleration a pair is given (m/s^2).
        share: The share of the torque limits' deceleration a pair counts on (0, 1].
        a_lo: The joints' lowest accelerations (rad/s^2), (nv,), as their limits' rows bound
            them; None: no bound.
        a_hi: Their highest (rad/s^2), (nv,); None: no bound.
    """

    M: np.ndarray
    h: np.ndarray
    tau_min: np.ndarray
    tau_max: np.ndarray
    b_max: float
    share: float
    a_lo: np.ndarray | None = None
    a_hi: np.ndarray | None = None

    def of(self, rows: np.ndarray, d_ddot0: np.ndarray) -> np.ndarray:
        """Each pair's deceleration (m/s^2), (P,), for its row ``g J`` and ``d_ddot0``."""
        n = len(self.h)
        out, work = np.empty(len(d_ddot0)), np.zeros(braking_scratch_shape(n))
        lo = np.full(n, -np.inf) if self.a_lo is None else self.a_lo
        hi = np.full(n, np.inf) if self.a_hi is None else self.a_hi
        args = (self.M, self.h, self.tau_min, self.tau_max, rows, d_ddot0)
        formulas.braking_decelerations(*args, self.b_max, self.share, lo, hi, work, out)
        return out


def pair_terms(
    positions: np.ndarray,
    jacobians: np.ndarray,
    biases: np.ndarray,
    v: np.ndarray,
    radii: np.ndarray,
    obstacles: Sequence[Obstacle],
    t: float,
    *,
    activation: float,
    look_ahead: float,
    half_inverse_b: float = 0.0,
    braking: Braking | None = None,
) -> PairTerms:
    """The pairs of points ``(positions (m, 3), jacobians (m, 3, nv), biases (m, 3))``.

    Args:
        positions: The points' world positions (m), (m, 3).
        jacobians: Their translational Jacobians (m/rad), (m, 3, nv).
        biases: Their accelerations at zero joint acceleration (m/s^2), (m, 3).
        v: Joint velocity (rad/s), (nv,).
        radii: The points' radii (m), (m,).
        obstacles: The obstacles.
        t: Time (s).
        activation: A pair is near when :func:`~avoidance.terms.formulas.approach_distance`
            is below this (m) ...
        look_ahead: ... with this look-ahead (s) ...
        half_inverse_b: ... and this ``1 / (2 b)`` (s^2/m; 0: no stopping distance).
        braking: Each pair's own ``b`` from the torque limits, for the record; None: none.
    """
    m, o, n = len(positions), len(obstacles), v.shape[0]
    d, rate, acc = np.zeros((m, o)), np.zeros((m, o)), np.zeros((m, o))
    rows = np.zeros((m, o, n))
    for i in range(m):
        p_dot = jacobians[i] @ v
        for j, ob in enumerate(obstacles):
            dij, grad, dd, ddd = ob.distance_terms(positions[i], p_dot, biases[i], t, radii[i])
            d[i, j], rate[i, j], acc[i, j] = dij, dd, ddd
            rows[i, j] = grad @ jacobians[i]
    rows = rows.reshape(m * o, n)
    b = None if braking is None else braking.of(rows, acc.ravel())
    near = formulas.approach_distance(d, rate, look_ahead, half_inverse_b) < activation
    return PairTerms(d.ravel(), rate.ravel(), acc.ravel(), rows, near.ravel(), b)


@dataclass(frozen=True)
class KnotPairs:
    """Every pair at every knot of a horizon, linearised about the plan (K knots, P pairs).

    Attributes:
        d: Distance at the plan's knot (m), (K, P).
        rows: ``g J`` at the knot (m/rad), (K, P, nv).
        bound: Lower bound of ``rows . delta`` for ``d >= d_s`` to first order (m), (K, P).
        on: Whether each knot row is on, (K, P).
    """

    d: np.ndarray
    rows: np.ndarray
    bound: np.ndarray
    on: np.ndarray


def knot_pairs(
    positions: np.ndarray,
    jacobians: np.ndarray,
    radii: np.ndarray,
    obstacles: Sequence[Obstacle],
    times: np.ndarray,
    displacements: np.ndarray,
    *,
    safety: float,
    activation: float,
    near_now: np.ndarray,
) -> KnotPairs:
    """The knot pairs of a horizon.

    Args:
        positions: Points at the knots (m), (K, m, 3).
        jacobians: Their Jacobians (m/rad), (K, m, 3, nv).
        radii: The points' radii (m), (m,).
        obstacles: The obstacles.
        times: The knots' times (s), (K,).
        displacements: The plan's joint displacements at the knots (rad), (K, nv).
        safety: ``d_s`` (m).
        activation: A knot row is on when the plan brings its pair nearer than this (m) ...
        near_now: ... or when the pair is near now, (P,).
    """
    K, m = positions.shape[:2]
    o, n = len(obstacles), jacobians.shape[-1]
    rows = np.zeros((K, m, o, n))
    dist = np.zeros((K, m, o))
    for j, ob in enumerate(obstacles):
        d, grad = ob.distance_field(positions, times)
        dist[:, :, j] = d - radii[None, :]
        rows[:, :, j] = np.einsum("kmi,kmin->kmn", grad, jacobians)
    bound = safety - dist + np.einsum("kmon,kn->kmo", rows, displacements)
    on = (dist < activation) | near_now.reshape(m, o)[None]
    P = m * o
    return KnotPairs(
        dist.reshape(K, P), rows.reshape(K, P, n), bound.reshape(K, P), on.reshape(K, P)
    )
