r"""Slowing down along a joint path within the torque limits: a constant path deceleration.

Along a path :math:`q(s)` (:class:`~avoidance.stops.paths.JointPath`) traversed at the speed
:math:`\dot s`, with :math:`w = \dot s^2`, the joint torque is affine in :math:`\ddot s` and
:math:`w`:

.. math::
    \tau = m(s)\,\ddot s + c(s)\,w + g(s), \qquad m = M q', \quad
    c = M q'' + C(q, q') q', \quad g = g(q)

(the coefficients of time-optimal path parameterisation; Pinocchio gives them at each sample).
The stop starts at the path's own speed (:math:`w = 1`) and slows at the constant
:math:`\ddot s = -\beta`, so :math:`w(s) = 1 - 2 \beta s`, it comes to rest at
:math:`s_{stop} = 1 / (2 \beta)` after :math:`1 / \beta` s, and at every sample the torque
:math:`\tau = (c + g) - \beta\,(m + 2 s\, c)` is affine in :math:`\beta`: each joint's limits
give an interval of :math:`\beta`: :func:`~avoidance.stops.kernels.assess` finds the largest
:math:`\beta` that every sample of the stop allows. :func:`profile_at` and :func:`time_at` are the
stop's clock.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["profile_at", "time_at"]


@njit(cache=True, nogil=True)
def time_at(beta, s):
    """The time (s) the stop takes to reach path parameter ``s``; ``1 / beta`` at its end."""
    w = 1.0 - 2.0 * beta * s
    if w <= 0.0:
        return 1.0 / beta
    return (1.0 - math.sqrt(w)) / beta


@njit(cache=True, nogil=True)
def profile_at(beta, e):
    """``(s, s_dot, s_ddot)`` of the stop ``e`` s after its start (rest after ``1 / beta``)."""
    end = 1.0 / beta
    if e >= end:
        return 0.5 / beta, 0.0, 0.0
    e = max(e, 0.0)
    return e - 0.5 * beta * e * e, 1.0 - beta * e, -beta
