"""``JointTrajectory``: a joint reference on a fixed time grid, as planners return it.

Between two grid times the reference is the parabola of constant acceleration
``q(t_k + s) = q_k + v_k s + a_k s^2 / 2`` (``v`` and ``a`` likewise), which is exactly what a
computed-torque loop with a zero-order-hold torque reproduces. Before the first grid time the
trajectory rests at its first point, after the last one at its last point (zero velocity and
acceleration).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robots.errors import InvalidParameter

__all__ = ["JointTrajectory", "central_differences"]


@dataclass(frozen=True)
class JointTrajectory:
    """Joint positions, velocities and accelerations on a uniform time grid.

    Attributes:
        t: Grid times (s), shape (N,), uniform step ``dt``.
        q: Positions (rad), shape (N, nq).
        v: Velocities (rad/s), shape (N, nv).
        a: Accelerations (rad/s^2), shape (N, nv), held over each grid interval.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.t)
        if n < 1 or self.q.shape[0] != n or self.v.shape[0] != n or self.a.shape[0] != n:
            raise InvalidParameter("t", self.t, "arrays t, q, v, a with the same number of rows")
        for name in ("t", "q", "v", "a"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise InvalidParameter(name, getattr(self, name), "finite values")

    @property
    def dt(self) -> float:
        """The grid step (s); 0 for a single point."""
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

    @property
    def duration(self) -> float:
        """Last grid time minus first (s)."""
        return float(self.t[-1] - self.t[0])

    def index(self, t: float) -> int:
        """The grid interval holding time ``t`` (clamped to the grid)."""
        if len(self.t) == 1 or t <= self.t[0]:
            return 0
        k = int(np.floor((t - self.t[0]) / self.dt + 1e-9))
        return min(k, len(self.t) - 1)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, v, a) at time ``t`` (s): the constant-acceleration parabola of its interval."""
        if t < self.t[0]:
            return self.q[0].copy(), np.zeros_like(self.v[0]), np.zeros_like(self.a[0])
        if t > self.t[-1] + 1e-12:
            return self.q[-1].copy(), np.zeros_like(self.v[0]), np.zeros_like(self.a[0])
        k = self.index(t)
        s = t - self.t[k]
        a = self.a[k]
        v = self.v[k] + a * s
        q = self.q[k] + self.v[k] * s + 0.5 * a * s * s
        return q, v, a.copy()

    def fine(self, factor: int) -> tuple[np.ndarray, np.ndarray]:
        """Times and positions at ``factor`` samples per grid interval (for clearance checks)."""
        if len(self.t) == 1:
            return self.t.copy(), self.q.copy()
        s = np.arange(factor) / factor * self.dt
        q = (
            self.q[:-1, None, :]
            + self.v[:-1, None, :] * s[None, :, None]
            + 0.5 * self.a[:-1, None, :] * (s * s)[None, :, None]
        )
        t = (self.t[:-1, None] + s[None, :]).ravel()
        return np.append(t, self.t[-1]), np.vstack([q.reshape(-1, q.shape[-1]), self.q[-1:]])

    def then(self, other: JointTrajectory) -> JointTrajectory:
        """This trajectory followed by ``other`` (which starts one step after this one ends)."""
        return JointTrajectory(
            np.concatenate([self.t, other.t]),
            np.vstack([self.q, other.q]),
            np.vstack([self.v, other.v]),
            np.vstack([self.a, other.a]),
        )


def central_differences(q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocities and accelerations of samples ``q`` (N, n) by central differences (SPEC 6.3).

    With ``v_k = (q_{k+1} - q_{k-1}) / 2 dt`` and ``a_k = (q_{k+1} - 2 q_k + q_{k-1}) / dt^2``,
    ``q_k + v_k dt + a_k dt^2 / 2 = q_{k+1}`` exactly: a corner of the path gets its velocity
    change as an acceleration impulse over one step. The ends use one-sided differences with
    zero acceleration.
    """
    v = np.zeros_like(q)
    a = np.zeros_like(q)
    if len(q) < 2:
        return v, a
    v[1:-1] = (q[2:] - q[:-2]) / (2.0 * dt)
    a[1:-1] = (q[2:] - 2.0 * q[1:-1] + q[:-2]) / (dt * dt)
    v[0] = (q[1] - q[0]) / dt
    v[-1] = (q[-1] - q[-2]) / dt
    return v, a
