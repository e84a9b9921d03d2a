r"""A late state brought up to now: the tick's answer to a known measurement delay.

A real arm's state reaches the controller some periods after it was measured (a fieldbus, a
driver, a filter). With the state ``d`` periods old (``state_delay``), a tick that acts on it as
if it were now commands a torque for where the arm was, and the disturbance observer pairs
each velocity change with the torque sent a period after the one that made it: on a plant 20 %
heavier than its model, the observer's estimate then follows the command's own jumps, and a
verified stop's backup is tracked late (the mismatched CRS arm went 4.4 mm into the wall).

:class:`StatePredictor` does what a Smith predictor does:

1. the measured state updates the observer, with the model's ``M`` and ``h`` there and the
   torque sent ``d + 1`` periods before (the one that made the velocity change it sees);
2. the state is then integrated forward through the model over the ``d`` periods since, with
   the torques that were sent over them (held, as the plant holds them), the observer's
   estimate added: :math:`a = \mathrm{ABA}(q, v, \tau + \hat d)`,
   :math:`q \leftarrow q \oplus dt\,(v + a\,dt/2)`, :math:`v \leftarrow v + a\,dt`.

The tick, its rows and its safety gate then run from the predicted state. What it assumes:
the delay is known and constant, in whole periods; the torques sent are what the arm got. Its
error is the model's over ``d`` periods, what the observer has not caught of the disturbance,
times :math:`d^2 dt^2 / 2` in position.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import pinocchio as pin

__all__ = ["StatePredictor", "make_predictor"]


class StatePredictor:
    """The measured state brought forward by ``delay`` periods (the module docstring).

    Args:
        model: The controller's model.
        dt: The control period (s).
        delay: How many periods old the measured state is (>= 1).
        observer: The tick's disturbance observer, or None.

    Attributes:
        sent: The torques sent (N m), the newest last, at most ``delay + 1``.
    """

    def __init__(self, model: pin.Model, dt: float, delay: int, observer=None) -> None:
        self.model, self.data = model, model.createData()
        self.dt, self.delay, self.observer = dt, delay, observer
        self.sent: deque[np.ndarray] = deque(maxlen=delay + 1)
        self._tau = np.zeros(model.nv)

    def reset(self) -> None:
        """Forget the torques sent (a new motion)."""
        self.sent.clear()

    def predict(self, q: np.ndarray, v: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The state now (rad, rad/s) from the one measured ``delay`` periods ago.

        The observer (if any) is updated with the measured state first. Right after a reset
        fewer torques are known than the delay: the state is brought forward over those.
        """
        model, data = self.model, self.data
        if self.observer is not None:
            M = pin.crba(model, data, q)
            self.observer.correct(M, pin.nonLinearEffects(model, data, q, v), v, t)
        known = list(self.sent)[-self.delay :] if self.sent else []
        if not known:
            return q, v
        q, v = np.array(q, dtype=float), np.array(v, dtype=float)
        estimate = None if self.observer is None else self.observer.estimate
        dt = self.dt
        for tau in known:
            if estimate is not None:
                np.add(tau, estimate, out=self._tau)
                tau = self._tau
            a = pin.aba(model, data, q, v, tau)
            q = pin.integrate(model, q, dt * (v + (0.5 * dt) * a))
            v = v + dt * a
        return q, v

    def correct(self, M: np.ndarray, h: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        """``h`` less the observer's estimate (N m), the observer's ``correct`` for a late state.

        The observer was updated by :meth:`predict`, from the measured state.
        """
        return h if self.observer is None else self.observer.less(h)

    def applied(self, tau: np.ndarray) -> None:
        """The torque sent this tick (N m), (nv,).

        The observer is told the torque that made the velocity change the next measured state
        shows: the one sent ``delay`` periods before this one, once that many are known.
        """
        self.sent.append(np.array(tau, dtype=float))
        if self.observer is not None and len(self.sent) == self.delay + 1:
            self.observer.applied(self.sent[0])


def make_predictor(model: pin.Model, dt: float, delay: int, observer=None) -> StatePredictor | None:
    """The predictor of a tick whose state is ``delay`` periods late, or None (``delay`` 0)."""
    return StatePredictor(model, dt, delay, observer) if delay else None
