"""Joint paths a stop follows: stages of constant acceleration from a base configuration.

A :class:`JointPath` is what a stop slows down along (:mod:`avoidance.stops.verifier`): the
displacement ``dq`` from ``base`` is piecewise quadratic in the path parameter (s: the time the
path takes at its own speed), its first derivative piecewise linear and its second constant
over each stage; the last stage runs on without end. The stop starts at ``origin``. Two kinds:

- :meth:`JointPath.quadratic`: one stage, ``dq(s) = v s + a s^2 / 2``: the motion the tick's
  command starts (``a`` its acceleration) or, with ``a = 0``, the straight line the velocity
  points along;
- :meth:`JointPath.from_stages`: a plan's stages (its accelerations held over each), then its
  end velocity held (a straight line past its end); :meth:`JointPath.moved_onto` gives that
  path from a time inside it, moved onto a state near it: the state's offset in position kept,
  its offset in velocity blended out over ``blend`` s (a quadratic that takes it to 0), so that
  the path starts exactly at the state and then runs beside the plan.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numba import njit

__all__ = ["JointPath", "path_states", "stage_at"]


class JointPath:
    """Stages of constant acceleration from ``base``.

    Attributes:
        base: The configuration the displacements start from (rad), (nq,).
        starts: Every stage's start (s), (S,); the first is 0, increasing.
        dq: The displacement from ``base`` at each stage's start (rad), (S, nv).
        vel: The displacement's rate at each stage's start (rad/s), (S, nv).
        acc: Its second derivative over each stage (rad/s^2), (S, nv).
        origin: The path parameter the stop starts at (s).
    """

    __slots__ = ("acc", "base", "dq", "origin", "starts", "vel")

    def __init__(self, base, starts, dq, vel, acc, origin: float = 0.0) -> None:
        self.base, self.starts, self.dq, self.vel, self.acc = base, starts, dq, vel, acc
        self.origin = origin

    def __repr__(self) -> str:
        return f"JointPath(stages={len(self.starts)}, origin={self.origin:g})"

    @classmethod
    def quadratic(cls, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> JointPath:
        """``dq(s) = v s + a s^2 / 2`` from ``q`` (rad, rad/s, rad/s^2)."""
        n = len(v)
        return cls(
            np.array(q, dtype=float),
            np.zeros(1),
            np.zeros((1, n)),
            np.array(v, dtype=float).reshape(1, n),
            np.array(a, dtype=float).reshape(1, n),
        )

    @classmethod
    def from_stages(
        cls,
        q0: np.ndarray,
        starts: np.ndarray,
        dq: np.ndarray,
        vel: np.ndarray,
        acc: np.ndarray,
        duration: float,
    ) -> JointPath:
        """A plan's stages from its start ``q0``, its end velocity held after ``duration`` (s).

        ``starts`` (N,), ``dq``, ``vel``, ``acc`` (N, nv): as
        :class:`~controllers.online.horizon.plan.JointPlan` holds them.
        """
        last = duration - starts[-1]
        d_end = dq[-1] + last * vel[-1] + 0.5 * last * last * acc[-1]
        v_end = vel[-1] + last * acc[-1]
        return cls(
            np.array(q0, dtype=float),
            np.append(starts, duration),
            np.vstack([dq, d_end]),
            np.vstack([vel, v_end]),
            np.vstack([acc, np.zeros_like(v_end)]),
        )

    def from_origin(self, origin: float) -> JointPath:
        """The same path, the stop starting at ``origin`` (s)."""
        return JointPath(self.base, self.starts, self.dq, self.vel, self.acc, float(origin))

    def moved_onto(
        self, model: pin.Model, at: float, q: np.ndarray, v: np.ndarray, blend: float
    ) -> JointPath:
        """This path from ``at`` (s) on, moved to start at ``(q, v)`` (rad, rad/s).

        The displacement from ``q`` is this path's from ``at`` plus a correction that starts at
        ``v - dq'(at)`` and takes it to 0 at a constant rate over ``blend`` s.
        """
        starts, dq, vel, acc = moved_stages(self.starts, self.dq, self.vel, self.acc, at, v, blend)
        return JointPath(np.array(q, dtype=float), starts, dq, vel, acc)

    def rescaled(self, at: float, rate: float) -> JointPath:
        """The rest of this path from ``at`` (s, after the origin), ``rate`` times as fast.

        The same configurations in the same order: the path a stop part way along this one
        follows from where it is at its speed (``rate`` is its ``s_dot``, in (0, 1]).
        """
        x = self.origin + at
        k = max(int(np.searchsorted(self.starts, x, side="right")) - 1, 0)
        u = x - self.starts[k]
        first_dq = self.dq[k] + u * self.vel[k] + 0.5 * u * u * self.acc[k]
        first_vel = self.vel[k] + u * self.acc[k]
        starts = np.concatenate([[0.0], (self.starts[k + 1 :] - x) / rate])
        dq = np.vstack([first_dq, self.dq[k + 1 :]])
        vel = np.vstack([first_vel, self.vel[k + 1 :]]) * rate
        acc = self.acc[k:] * (rate * rate)
        return JointPath(self.base, starts, dq, vel, acc)

    def states(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Displacements, first and second derivatives ``s`` (s, (K,)) after the origin."""
        return path_states(self.starts, self.dq, self.vel, self.acc, s + self.origin)

    def state(self, model: pin.Model, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, dq', dq'')`` ``s`` after the origin: (nq,) rad, (nv,) rad/s, (nv,) rad/s^2."""
        d, qd, qdd = self.states(np.array([s]))
        return pin.integrate(model, self.base, d[0]), qd[0], qdd[0]


@njit(cache=True, nogil=True)
def stage_at(starts, x):
    """The stage holding the path parameter ``x`` (s), and ``x`` less its start: ``(k, u)``.

    The last stage at or before ``x`` (the first one for ``x`` before every start).
    """
    k = 0
    while k + 1 < starts.shape[0] and starts[k + 1] <= x:
        k += 1
    return k, x - starts[k]


@njit(cache=True, nogil=True)
def path_states(starts, dq, vel, acc, s):
    """The displacement, first and second derivative at every ``s`` (K,): (K, nv) each."""
    K, n = s.shape[0], dq.shape[1]
    d, qd, qdd = np.empty((K, n)), np.empty((K, n)), np.empty((K, n))
    for j in range(K):
        k, u = stage_at(starts, s[j])
        for i in range(n):
            d[j, i] = dq[k, i] + u * vel[k, i] + 0.5 * u * u * acc[k, i]
            qd[j, i] = vel[k, i] + u * acc[k, i]
            qdd[j, i] = acc[k, i]
    return d, qd, qdd


@njit(cache=True, nogil=True)
def moved_stages(starts, dq, vel, acc, at, v, blend):
    """The stages of a path from ``at``, moved to start at the velocity ``v``.

    Returns ``(starts, dq, vel, acc)`` from parameter 0 at ``at``: the stages met after it,
    split at ``blend``, with the correction ``dv s - dv s^2 / (2 blend)`` added before ``blend``
    and ``dv blend / 2`` after (``dv`` is ``v`` less the path's rate at ``at``), the
    displacements from the path's at ``at``.
    """
    S, n = starts.shape[0], dq.shape[1]
    k, u0 = stage_at(starts, at)
    d_at, dv = np.empty(n), np.empty(n)
    for c in range(n):
        d_at[c] = dq[k, c] + u0 * vel[k, c] + 0.5 * u0 * u0 * acc[k, c]
        dv[c] = v[c] - (vel[k, c] + u0 * acc[k, c])
    cuts = np.empty(S - k + 1)
    stage = np.empty(S - k + 1, dtype=np.int64)
    m = 0
    cuts[0], stage[0], m = 0.0, k, 1
    placed = False
    for i in range(k + 1, S):
        x = starts[i] - at
        if not placed and x > blend:
            cuts[m], stage[m], m, placed = blend, i - 1, m + 1, True
        if not (placed and x == blend):
            cuts[m], stage[m], m = x, i, m + 1
    if not placed and blend > cuts[m - 1]:
        cuts[m], stage[m], m = blend, S - 1, m + 1
    out_s, out_d, out_v, out_a = (
        cuts[:m].copy(),
        np.empty((m, n)),
        np.empty((m, n)),
        np.empty((m, n)),
    )
    for j in range(m):
        i, x = stage[j], cuts[j]
        u = x + at - starts[i]
        for c in range(n):
            d = dq[i, c] + u * vel[i, c] + 0.5 * u * u * acc[i, c] - d_at[c]
            w = vel[i, c] + u * acc[i, c]
            a = acc[i, c]
            if x < blend:
                d += dv[c] * x - 0.5 * dv[c] * x * x / blend
                w += dv[c] - dv[c] * x / blend
                a -= dv[c] / blend
            else:
                d += 0.5 * dv[c] * blend
            out_d[j, c], out_v[j, c], out_a[j, c] = d, w, a
    return out_s, out_d, out_v, out_a
