"""A plan's stops, verified where the plan is made: the tick then checks only what it changes.

Tracking a look-ahead plan, the tick's safety gate (:mod:`~controllers.online.single_step.gate`)
asks for a stop along the plan's path from the state its command leads to. The planner, beside the
loop, knows the plan before any tick tracks it, and checks the stop along the plan's own path
from every tick it may be tracked at (:func:`plan_stops`: ``count`` of them, one period apart).
The tick then only bounds how far its state is off the plan (:func:`offset_stop`): a PD law
tracking the stop from a state ``(dq, dv)`` off it keeps each joint within ``|dq| + |dv| /
(e w)`` of it (critically damped, ``w = sqrt(stop_kp)``), so each point within its levers times
that, and needs at most ``|M| (kp |e| + kv |e'|)`` more torque, which the stop's reserve (the
torque share it leaves) must hold with the observer's estimate. Where that does not hold (the
tick's rows turned it off the plan), the gate checks the stop along the plan moved onto the
state, as before.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from avoidance.stops import JointPath, StopCheck, StopVerifier
from avoidance.stops.kernels import offset_fit, plan_offset
from avoidance.stops.paths import path_states

__all__ = ["PlanStops", "TrackedPlan", "offset_stop", "plan_stops"]


class TrackedPlan(NamedTuple):
    """The plan a tick tracks, for its gate: its path, its stops (or None), its start (s)."""

    path: JointPath
    stops: PlanStops | None
    t0: float


class PlanStops(NamedTuple):
    """A plan's stops from the ticks that may track it.

    Attributes:
        start: The time the first stop starts (s): the end of the plan's first tick.
        dt: The ticks' period (s): stop ``j`` starts at ``start + j dt``.
        beta: Each stop's path deceleration (1/s^2), (count,); 0 where none is verified.
        clearance: Each one's clearance, a lower bound (m), (count,).
    """

    start: float
    dt: float
    beta: np.ndarray
    clearance: np.ndarray


def plan_stops(verifier: StopVerifier, path: JointPath, t0: float, dt: float, count: int):
    """The stops along the plan's ``path`` (its parameter 0 at ``t0``, s) from ``count`` ticks.

    Each is checked for its torque, velocity and joint limits, its clearance kept as a figure
    (the tick compares it with its own level).
    """
    beta, clearance = np.zeros(count), np.full(count, -np.inf)
    reach = 0.0
    for j in range(count):
        at = (j + 1) * dt
        check = verifier.along(path.from_origin(at), t0 + at, -np.inf, kind="plan", reach=reach)
        if not check.why and check.beta > 0.0:
            beta[j], clearance[j], reach = check.beta, check.clearance, check.length
    return PlanStops(t0 + dt, dt, beta, clearance)


def offset_stop(plan: TrackedPlan, t: float, q1, v1, gate) -> StopCheck | None:
    """The plan's stop from the end of the tick at ``t`` (s), from the state ``(q1, v1)`` off it.

    A :class:`~avoidance.stops.StopCheck` whose clearance is the planner's less the offset's
    (module docstring), or None where the plan has no verified stop from there or the offset
    does not fit (:func:`~avoidance.stops.kernels.offset_fit`). ``plan.path``'s origin is the
    end of the tick; ``gate``: the :class:`~controllers.online.single_step.gate.Gatekeeper` (its
    model, levers, gains, and this tick's ``floor``, mass matrix ``row_sums``, observer
    ``bias`` and torque ``reserve``).
    """
    stops = plan.stops
    j = round((t + stops.dt - stops.start) / stops.dt)
    if not 0 <= j < len(stops.beta) or stops.beta[j] <= 0.0:
        return None
    path, last = plan.path, float(stops.clearance[j])
    fit = (gate.verifier.levers, gate.kp, gate.kv, gate.row_sums, gate.bias, gate.reserve, last)
    if gate.flat:
        stages = (path.starts, path.dq, path.vel, path.acc, path.origin, path.base)
        clear = plan_offset(*stages, q1, v1, *fit)
    else:
        d, v_p, _ = path_states(path.starts, path.dq, path.vel, path.acc, np.array([path.origin]))
        q_p = pin.integrate(gate.model, path.base, d[0])
        clear = offset_fit(pin.difference(gate.model, q_p, q1), v1 - v_p[0], *fit)
    if clear == -np.inf or clear < gate.floor:  # the offset does not fit, or takes it in
        return None
    beta = float(stops.beta[j])
    return StopCheck("plan", True, clear, 1.0 / beta, beta, t + stops.dt, plan.path)
