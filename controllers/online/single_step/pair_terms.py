"""Every pair's distance terms at a single-step tick's state, in the kernels' buffers.

:class:`TickPairs` fills, per (point, obstacle) pair and then per pair of the collision
geometry (hulls through coal, or capsules in place), the distance ``d`` (m), its Jacobian row
``g J`` (m/rad), its rate ``d_dot`` (m/s) and ``d_ddot0``, its acceleration at zero joint
acceleration (m/s^2), into fixed arrays that :class:`~.fill.FusedFill`'s kernels read. Still
walls take a compiled product of the frames' places; other obstacles their own
``distance_terms_many``.
"""

from __future__ import annotations

import numpy as np

from avoidance.collision import CapsulePairs
from avoidance.geometry import Wall
from controllers.online.frames import PointFrames
from controllers.online.setup import Setup
from controllers.online.single_step import kernels

__all__ = ["TickPairs"]


def _static_walls(setup: Setup, n_pairs: int, radii: np.ndarray) -> tuple:
    """The walls' normals (o, 3) and offsets grown by each point's radius (m, (m, o)).

    Static walls only, the common case: the pair terms are a few products. Else ``(None,
    None)``.
    """
    obstacles = setup.obstacles
    if not (n_pairs and all(isinstance(ob, Wall) and not ob.moving for ob in obstacles)):
        return None, None
    offsets = np.array([ob.offset for ob in obstacles])
    return np.array([ob.normal for ob in obstacles]), offsets[None, :] + radii[:, None]


class TickPairs:
    """The pairs' terms of one controller (the module docstring).

    Args:
        frames: The controller's point frames (their places, Jacobians and rates this tick).
        setup: The controller's arguments (its points, obstacles and collision geometry).

    Attributes:
        point_pairs: How many (point, obstacle) pairs come first.
        count: How many pairs in all.
        d, gJ, dd, ddd: Their distance (m), row (m/rad, (count, nv)), rate (m/s) and
            acceleration at zero joint acceleration (m/s^2), filled by :meth:`compute`.
        walls, wall_offsets: The still walls' normals and offsets grown by the points' radii
            (None where an obstacle is not a still wall).
    """

    def __init__(self, frames: PointFrames, setup: Setup) -> None:
        self.frames, self.setup, n = frames, setup, setup.robot.nv
        self.point_pairs = k = len(setup.points) * len(setup.obstacles)
        self.count = k + (0 if setup.collision is None else setup.collision.count)
        self.gJ, self.d, self.dd, self.ddd = np.zeros((self.count, n)), *np.zeros((3, self.count))
        self.walls, self.wall_offsets = _static_walls(setup, self.count, frames.radii)

    def compute(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Every pair's terms at time ``t`` (s); the geometry's rows to merge (None: none).

        The rows to merge into others, the rows they go into, and their norms' ratios
        (nearly parallel rows of the hulls' look-ahead witnesses, or of two capsules).
        """
        self._point_pairs(t)
        return None if self.setup.collision is None else self._geometry_pairs(t)

    def _point_pairs(self, t: float) -> None:
        """The (point, obstacle) pairs' terms, the first ``point_pairs`` entries."""
        k = self.point_pairs
        if not k:
            return
        fr, d, dd, ddd, gJ = self.frames, self.d[:k], self.dd[:k], self.ddd[:k], self.gJ[:k]
        if self.walls is not None:
            args = (fr.Jp, fr.B, fr.P, fr.Pd, fr.point_frames, self.walls, self.wall_offsets)
            kernels.wall_pairs(*args, gJ, d, dd, ddd)
            return
        rows, obstacles = fr.point_frames, self.setup.obstacles
        m, o = len(rows), len(obstacles)
        G = np.empty((m, o, 3))
        P, Pd, B = fr.P[rows], fr.Pd[rows], fr.B[rows]
        for j, ob in enumerate(obstacles):
            d[j::o], G[:, j], dd[j::o], ddd[j::o] = ob.distance_terms_many(P, Pd, B, t, fr.radii)
        gJ[:] = np.matmul(G, fr.Jp[rows]).reshape(m * o, self.setup.robot.nv)

    def _geometry_pairs(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The collision geometry's pairs' terms, after the point pairs.

        Returns the rows to merge into others, the rows they go into, and their norms' ratios.
        """
        k, fr, collision = self.point_pairs, self.frames, self.setup.collision
        if isinstance(collision, CapsulePairs):  # written in place
            collision.fill(
                fr.q, fr.v, t, fr.data, self.d[k:], self.gJ[k:], self.dd[k:], self.ddd[k:]
            )
            source, target, scale = collision.merged
            return k + source, k + target, scale
        terms = collision.terms(fr.q, fr.v, t, data=fr.data)
        self.d[k:], self.gJ[k:], self.dd[k:], self.ddd[k:] = (
            terms.d,
            terms.rows,
            terms.d_dot,
            terms.d_ddot0,
        )
        return k + terms.merge, k + terms.merge - 1, terms.scale
