r"""A stop's clearance: the checked points against the obstacles along a path, bounded.

:class:`StopClearance` takes the points' places at samples of a stop and gives a lower bound
on their clearance over the whole stop: at the samples exactly, between them by the chord and
the curve's sag (:mod:`~avoidance.stops.levers`: ``h^2 |p''| / 8`` off the chord over an
interval of length ``h``), an interval halved where that bound is below the floor. For an
obstacle whose distance is affine in the position (a still wall) the chord's lowest is at an
end; for any other it is at least ``(d_a + d_b - |p_b - p_a|) / 2`` (the distance is
1-Lipschitz), and a moving obstacle's change over the interval is taken off as well. Far from
every obstacle the start alone is enough: its clearance less how far each point can move along
the path (:func:`far_bound`). A moving obstacle is also checked against the arm at rest where
the stop ends, for ``hold`` s after it: the stop answers for an obstacle that comes to the arm
that long, not longer.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from avoidance.geometry import Obstacle, Wall
from avoidance.shapes import Box
from avoidance.stops.field_kernels import (
    box_clearances,
    chord_clearance,
    wall_clearances,
    wall_stop_clearance,
)
from avoidance.stops.kernels import far_clearance
from avoidance.stops.paths import JointPath

__all__ = ["StopClearance", "robust_all"]

Places = Callable[[JointPath, float, np.ndarray], None]  # places(path, s, out (m, 3))


def robust_all(D: np.ndarray, D0: np.ndarray, error: float) -> np.ndarray:
    """:func:`~.kernels.robust` of every sample's clearances ``D`` (K, m, o), starts ``D0``."""
    if error == 0.0:
        return D
    return D - error * np.maximum(D0[None] - D, 0.0)


def _still_box(obstacle: Obstacle) -> bool:
    return isinstance(obstacle, Box) and not obstacle.moving


class StopClearance:
    """The clearance side of a stop check, for one set of points and obstacles.

    Args:
        places: ``places(path, s, out)`` writes the points' places (m) ``s`` along ``path``
            into ``out`` (m, 3).
        radii: The points' radii (m), (m,).
        levers: The points' levers (:func:`~avoidance.stops.levers.lever_bounds`), (m, nv).
        obstacles: The obstacles.
        refinements: How many halvings an interval may take in all (``2**refinements``).
        hold: How long (s) the arm at rest after a stop is checked against moving obstacles.
        error: How much heavier than the model the plant may be (a fraction): each pair's
            approach over the stop is lengthened by it (:func:`~.kernels.robust`).
    """

    def __init__(
        self,
        places: Places,
        radii: np.ndarray,
        levers: np.ndarray,
        obstacles: Sequence[Obstacle],
        refinements: int = 6,
        hold: float = 0.25,
        error: float = 0.0,
    ) -> None:
        self.places, self.radii, self.levers = places, np.asarray(radii, float), levers
        self.error = error
        self.obstacles, self.refinements, self.hold = list(obstacles), refinements, hold
        self.points = len(self.radii)
        self.linear = np.array([isinstance(o, Wall) and not o.moving for o in self.obstacles])
        self.moving = any(o.moving for o in self.obstacles)
        self.empty = not self.obstacles or not self.points
        self._walls = None
        if self.obstacles and all(self.linear):
            self._walls = np.array([o.normal for o in self.obstacles], dtype=float)
            offsets = np.array([o.offset for o in self.obstacles], dtype=float)
            self._wall_offsets = offsets[None, :] + self.radii[:, None]
        still_boxes = [o for o, ob in enumerate(self.obstacles) if _still_box(ob)]
        self._boxes = None
        if still_boxes and self._walls is None:  # compiled: the solids' generic field is slow
            chosen = [self.obstacles[o] for o in still_boxes]
            self._boxes = (
                np.array(still_boxes, dtype=np.int64),
                np.array([b.center for b in chosen], dtype=float),
                np.array([b.rotation for b in chosen], dtype=float),
                np.array([b.half_extents for b in chosen], dtype=float),
            )
        self._travel = np.zeros(self.points)
        self._no_step = np.zeros(levers.shape[1])
        self._start = np.zeros((self.points, len(self.obstacles)))  # D0 unread without error
        self._no_gradient = np.zeros((0, 0, 0, 3))  # chord_clearance then uses no plane

    def distances(self, P: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Clearances (m) of every point to every obstacle at every sample: (K, m, o)."""
        return self.fields(P, t)[0]

    def fields(self, P: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """The clearances (K, m, o) and their gradients in the position (K, m, o, 3).

        The gradients are None where every obstacle is a still wall (its normal).
        """
        out = np.empty((len(P), self.points, len(self.obstacles)))
        if self._walls is not None:
            wall_clearances(P, self._walls, self._wall_offsets, out)
            return out, None
        G = np.empty((*out.shape, 3))
        boxes = () if self._boxes is None else self._boxes[0]
        for o, obstacle in enumerate(self.obstacles):
            if o not in boxes:
                d, G[:, :, o] = obstacle.distance_field(P, t)
                out[:, :, o] = d - self.radii[None, :]
        if self._boxes is not None:
            box_clearances(P, *self._boxes, self.radii, out, G)
        return out, G

    def far_bound(self, s: np.ndarray, V: np.ndarray, near: np.ndarray, stepped=None) -> float:
        """The start's clearances less each point's travel along the samples.

        ``near`` (m, (m, o)): clearances at the start, or at a state ``stepped`` (rad, (nv,):
        per joint) from it; ``s`` (K,) and ``V`` (nv, K): the samples and the path's first
        derivative there (:func:`~.kernels.far_clearance`). -inf with moving obstacles.
        """
        if self.empty:
            return np.inf
        if self.moving:
            return -np.inf
        step = self._no_step if stepped is None else stepped
        return far_clearance(s, V, self.levers, near, step, self.error, self._travel)

    def along(self, path: JointPath, s, P, times, floor: float) -> float:
        """The lowest clearance (m) over samples ``s`` of ``path`` (places ``P``, times).

        ``times(s)`` gives the samples' times (s). It stops at the first sample below
        ``floor`` (the stop fails whatever the rest) and halves an interval only while its
        ends are above it.
        """
        if self.empty:
            return np.inf
        if self._walls is not None:
            bounds = np.empty(len(s) - 1)
            D0 = self._start if self.error == 0.0 else self.distances(P[:1], times(s[:1]))[0]
            wall = (self._walls, self._wall_offsets, self.levers)
            stages = (path.starts, path.vel, path.acc, path.origin)
            low = wall_stop_clearance(s, P, *wall, *stages, D0, self.error, bounds)
        else:
            t = times(s)
            D, G = self.fields(P, t)
            D0 = D[0]
            low = float(robust_all(D, D0, self.error).min())
            bounds = self.chords(path, s, P, D, t, D0, G) if low >= floor else None
        if low < floor:
            return low
        tightest = float(bounds.min(initial=np.inf))
        if tightest >= floor:
            return min(low, tightest)
        budget = [2**self.refinements]  # midpoints this stop may still take
        for j in np.flatnonzero(bounds < floor):
            ends = (s[j], s[j + 1], P[j], P[j + 1])
            low = min(low, self._halved(path, *ends, times, floor, budget, D0))
            if low < floor:
                return low
        return min(low, float(bounds[bounds >= floor].min(initial=np.inf)))

    def chords(self, path: JointPath, s, P, D, t, D0, G=None, error=None) -> np.ndarray:
        """Each interval's lowest clearance by the chord bound (m), (K - 1,).

        ``D0`` (m, o): each pair's clearance where the stop starts (for the model error);
        ``G`` (K, m, o, 3): the clearances' gradients at the samples, for the still
        obstacles' supporting planes (:func:`~.field_kernels.chord_clearance`), or None;
        ``error``: the model error to count (None: this side's own).
        """
        error = self.error if error is None else error
        if G is None:
            G = self._no_gradient
        moved = np.zeros((len(s) - 1, len(self.obstacles)))
        if self.moving:
            later = self.distances(P[:-1], t[1:])
            moved[:] = np.abs(later - D[:-1]).max(axis=1)
        out = np.empty(len(s) - 1)
        stages = (path.starts, path.vel, path.acc)
        chord_clearance(
            s + path.origin, P, D, G, self.linear, self.levers, *stages, moved, D0, error, out
        )
        return out

    def _halved(self, path, sa, sb, Pa, Pb, times, floor, budget: list, D0) -> float:
        """The interval ``[sa, sb]``'s lowest clearance, halved while ``budget`` lasts."""
        if budget[0] <= 0:
            return -np.inf  # not shown clear within the budget
        budget[0] -= 1
        s = np.array([sa, 0.5 * (sa + sb), sb])
        P = np.empty((3, self.points, 3))
        P[0], P[2] = Pa, Pb
        self.places(path, s[1], P[1])
        t = times(s)
        D, G = self.fields(P, t)
        low = float(robust_all(D, D0, self.error).min())
        if low < floor:
            return low
        bounds = self.chords(path, s, P, D, t, D0, G)
        for j in range(2):
            if bounds[j] >= floor:
                low = min(low, float(bounds[j]))
            else:
                ends = (s[j], s[j + 1], P[j], P[j + 1])
                low = min(low, self._halved(path, *ends, times, floor, budget, D0))
            if low < floor:
                return low
        return low

    def at_rest(self, P_end: np.ndarray, t_end: float) -> float:
        """Moving obstacles against the arm at rest: the lowest clearance (m).

        The places ``P_end`` (m, 3) from ``t_end`` for ``hold`` s, by the chord bound in time.
        """
        if not self.moving or self.empty or self.hold <= 0.0:
            return np.inf
        t = t_end + self.hold * np.linspace(0.0, 1.0, 9)
        P = np.broadcast_to(P_end, (len(t), *P_end.shape)).copy()
        D = self.distances(P, t)
        moved = np.abs(np.diff(D, axis=0))
        return float(np.minimum(D.min(), (0.5 * (D[:-1] + D[1:] - moved)).min()))

    def of_samples(self, path: JointPath, s, P, t, error: float | None = None) -> float:
        """The lowest clearance bound (m) over samples, no interval halved (a rollout's).

        ``error``: the model error to count (None: this side's own; 0 for a rollout on the
        heavier plant itself).
        """
        if self.empty:
            return np.inf
        error = self.error if error is None else error
        D, G = self.fields(P, t)
        low = float(robust_all(D, D[0], error).min())
        chords = self.chords(path, s, P, D, t, D[0], G, error)
        return min(low, float(chords.min(initial=np.inf)))
