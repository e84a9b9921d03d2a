r"""An estimate of the joint torque the model does not explain, for the on-line controllers.

Computed torque assumes the plant is the model: :math:`M(q)\,a + h(q, v) = \tau`. A real arm
is :math:`M(q)\,a + h(q, v) = \tau + d`, with :math:`d` what the model misses: mass and inertia
errors, a payload, joint friction. :class:`DisturbanceObserver` estimates :math:`d` from what
the controller measures every tick, the inverse-dynamics residual over the last period,

.. math::
    d_{meas} = \bar M\,\frac{v_k - v_{k-1}}{dt} + \bar h - \tau_{k-1},

(:math:`\bar M, \bar h` the mean of the model's at the two measured states), low-pass
filtered at ``bandwidth`` (rad/s): :math:`\hat d_k = \hat d_{k-1} + \alpha (d_{meas} -
\hat d_{k-1})`, :math:`\alpha = 1 - e^{-\text{bandwidth}\,dt}`, and clipped to
``limit`` (N m, per joint). The controller then uses :math:`h - \hat d` in place of
:math:`h` everywhere: in the torque it sends (:math:`\tau = M a + h - \hat d`, so that the arm
does the acceleration the QP chose) and in its torque rows (so that the rows hold for the arm,
not for the model).

What it assumes, and what it cannot see: :math:`d` changes slowly against the bandwidth (a
step in :math:`d` is followed with a time constant of 1 / bandwidth; the acceleration-dependent
part of a mass error is followed with that lag); the measured velocity is not too noisy
(the residual differentiates it once: noise of :math:`\sigma` rad/s gives about
:math:`\sigma \sqrt{\alpha / 2} / dt` times the inertia on :math:`\hat d`); the measurement
delay is not modelled (a state one tick late pairs the velocity change with the command
before the one that caused it: its error is the command's change over a tick, averaged by the
filter). A disturbance it attributes to the joints is cancelled whatever its cause, so a
collision with something the controller does not know of would be pushed through: the
``limit`` bounds what it may cancel.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["DisturbanceObserver", "make_observer"]


class DisturbanceObserver:
    """The unmodelled joint torque, estimated from the measured velocities (module docstring).

    The update is one compiled kernel on preallocated arrays (:func:`_observe`): it adds about
    a microsecond to the tick.

    Args:
        nv: Number of joint velocities.
        dt: Control period (s).
        bandwidth: Filter bandwidth (rad/s, > 0).
        limit: Bound on each joint's estimate (N m), shape (nv,).

    Attributes:
        estimate: The current estimate (N m), shape (nv,); 0 until two ticks are seen.
    """

    def __init__(self, nv: int, dt: float, bandwidth: float, limit: np.ndarray) -> None:
        self.dt, self.bandwidth = dt, bandwidth
        self.alpha = 1.0 - np.exp(-bandwidth * dt)
        self.limit = np.array(limit, dtype=float)
        self.estimate = np.zeros(nv)
        self._M = np.zeros((nv, nv))
        self._h, self._v, self._tau = np.zeros(nv), np.zeros(nv), np.zeros(nv)
        self._out = np.zeros(nv)
        self._seen, self._t = False, 0.0

    def reset(self) -> None:
        """Forget the estimate and the last tick (a new motion)."""
        self.estimate[:] = 0.0
        self._seen = False

    def correct(self, M: np.ndarray, h: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        """This tick's ``h - estimate`` (N m), the estimate first updated.

        A tick that does not follow the last one by one period (a new motion, a state from
        elsewhere) starts the estimate again from 0: a velocity change across such a gap says
        nothing about the arm. The array returned is the observer's own, overwritten by the
        next call.

        Args:
            M: The model's joint-space inertia at the measured q (kg m^2), (nv, nv); only its
                upper triangle is read (Pinocchio's CRBA sets that).
            h: The model's nonlinear effects at the measured (q, v) (N m), (nv,).
            v: The measured velocity (rad/s), (nv,).
            t: The tick's time (s).
        """
        if self._seen and abs(t - self._t - self.dt) > 0.5 * self.dt:
            self.reset()
        self._t = t
        _observe(
            M, h, v, self._M, self._h, self._v, self._tau, self.estimate,
            self.alpha, 1.0 / self.dt, self.limit, self._seen, self._out,
        )  # fmt: skip
        return self._out

    def less(self, h: np.ndarray) -> np.ndarray:
        """``h - estimate`` (N m) without an update (the observer's own array, as ``correct``)."""
        np.subtract(h, self.estimate, out=self._out)
        return self._out

    def applied(self, tau: np.ndarray) -> None:
        """The torque sent this tick (N m), (nv,): held over the period the next tick sees."""
        self._tau[:] = tau
        self._seen = True


@njit(cache=True, nogil=True)
def _observe(M, h, v, M0, h0, v0, tau0, est, alpha, inv_dt, limit, seen, out):
    """One update of the estimate ``est`` in place, and ``out = h - est``.

    The residual ``0.5 (M + M0) (v - v0) / dt + 0.5 (h + h0) - tau0`` uses the upper
    triangles of ``M`` (this tick's) and ``M0`` (the last tick's, kept here); ``est`` moves
    ``alpha`` of the way to it and is clipped to ``+-limit``. Then this tick's ``M``, ``h`` and
    ``v`` are kept for the next.
    """
    n = h.shape[0]
    if seen:
        for i in range(n):
            r = 0.5 * (h[i] + h0[i]) - tau0[i]
            for j in range(n):
                if j >= i:
                    m = M[i, j] + M0[i, j]
                else:
                    m = M[j, i] + M0[j, i]
                r += 0.5 * m * (v[j] - v0[j]) * inv_dt
            e = est[i] + alpha * (r - est[i])
            est[i] = min(max(e, -limit[i]), limit[i])
    for i in range(n):
        for j in range(i, n):
            M0[i, j] = M[i, j]
        h0[i] = h[i]
        v0[i] = v[i]
        out[i] = h[i] - est[i]


def make_observer(
    bandwidth: float, limit_fraction: float, nv: int, dt: float, torque_limit: np.ndarray
) -> DisturbanceObserver | None:
    """The observer of a controller's settings, or None when ``bandwidth`` is 0 (off).

    Args:
        bandwidth: ``disturbance_bandwidth`` (rad/s).
        limit_fraction: ``disturbance_limit``: the bound on the estimate, as a fraction of
            each joint's torque limit.
        nv: Number of joint velocities.
        dt: Control period (s).
        torque_limit: The controller's torque limits (N m), (nv,).
    """
    if bandwidth <= 0.0:
        return None
    return DisturbanceObserver(nv, dt, bandwidth, limit_fraction * np.asarray(torque_limit))
