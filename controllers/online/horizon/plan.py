"""A joint trajectory made by the look-ahead planner, stamped with its time, and sampled by it.

:class:`JointPlan` is what :meth:`~controllers.online.horizon.qp.HorizonAvoidance.plan` returns:
the horizon's accelerations, held over each stage, from a start state ``(q0, v0)`` at time
``t0``. :meth:`JointPlan.sample` gives the position, velocity and acceleration of the plan at
any time inside it (exactly the double integrator the QP planned with);
:meth:`JointPlan.tracking_task` the task the tracking tick of :class:`~controllers.LocalAvoidance`
asks every tick, one compiled call on an arm of revolute and prismatic joints.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from avoidance.stops import JointPath
from controllers.online.single_step import kernels
from controllers.online.single_step.tracked_plan import plan_stops
from controllers.online.tick_tasks import JointTask, ReferenceTask, ToolTask

__all__ = ["JointPlan", "PlanRequest", "answer", "predicted", "sampled_by_addition", "tracking"]


@dataclass(frozen=True, eq=False)
class JointPlan:
    """A planned joint trajectory.

    Attributes:
        t0: Time of its start state (s).
        q0: Start configuration (rad), (nq,).
        v0: Start velocity (rad/s), (nv,).
        starts: Start time of every stage after ``t0`` (s), (N,); the first is 0.
        a: The acceleration held over every stage (rad/s^2), (N, nv).
        dq: The displacement from ``q0`` at every stage start (rad), (N, nv).
        vel: The velocity at every stage start (rad/s), (N, nv).
        duration: Its length (s): it ends at ``t0 + duration``.
        requested: Time of the measured state it was planned from (s); ``t0`` is later by the
            planner's latency, the state at ``t0`` predicted.
        plan_time: Wall time the planner took (s).
        level: The planner's ladder level (``"qp"``).
        seq: The number of the request it answers.
        stops: Its stops from the ticks that may track it
            (:class:`~controllers.online.single_step.tracked_plan.PlanStops`), where the planner
            checks them.
        stage_starts: ``starts`` as an array (s), (N,), for compiled code.
    """

    t0: float
    q0: np.ndarray
    v0: np.ndarray
    starts: tuple[float, ...]
    a: np.ndarray
    dq: np.ndarray
    vel: np.ndarray
    duration: float
    requested: float
    plan_time: float = 0.0
    level: str = "qp"
    seq: int = -1
    stops: Any = field(default=None, repr=False)
    stage_starts: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "stage_starts", np.array(self.starts, dtype=float))

    @classmethod
    def from_stages(
        cls,
        t0: float,
        q0: np.ndarray,
        v0: np.ndarray,
        h: np.ndarray,
        a: np.ndarray,
        requested: float,
        plan_time: float = 0.0,
        seq: int = -1,
    ) -> JointPlan:
        """The plan of accelerations ``a`` (N, nv) held over stages of lengths ``h`` (N,) (s)."""
        N, n = a.shape
        dq, vel = np.zeros((N, n)), np.zeros((N, n))
        vel[0] = v0
        for k in range(1, N):
            hk = h[k - 1]
            dq[k] = dq[k - 1] + hk * vel[k - 1] + 0.5 * hk * hk * a[k - 1]
            vel[k] = vel[k - 1] + hk * a[k - 1]
        starts = tuple(float(x) for x in np.concatenate([[0.0], np.cumsum(h)[:-1]]))
        return cls(
            float(t0),
            np.array(q0, dtype=float),
            np.array(v0, dtype=float),
            starts,
            np.array(a, dtype=float),
            dq,
            vel,
            float(np.sum(h)),
            float(requested),
            float(plan_time),
            seq=int(seq),
        )

    @property
    def end(self) -> float:
        """Its last time (s)."""
        return self.t0 + self.duration

    def covers(self, t: float) -> bool:
        """Whether ``t`` (s) lies inside the plan."""
        return self.t0 - 1e-12 <= t <= self.end

    def sample(self, model: pin.Model, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, v, a)`` of the plan at time ``t`` (s), clamped into ``[t0, end]``.

        Shapes (nq,), (nv,), (nv,); the configuration is ``q0`` integrated by the displacement
        on ``model``'s configuration space.
        """
        s = self.offset(t)
        k = bisect_right(self.starts, s) - 1
        u = s - self.starts[k]
        a = self.a[k]
        dq = self.dq[k] + u * self.vel[k] + (0.5 * u * u) * a
        return pin.integrate(model, self.q0, dq), self.vel[k] + u * a, a

    def offset(self, t: float) -> float:
        """Time ``t`` (s) as time into the plan (s), clamped into ``[0, duration]``."""
        return min(max(t - self.t0, 0.0), self.duration)

    def tracking_task(
        self, model: pin.Model, flat: bool, q, v, t: float, kp: float, kv: float, out
    ) -> np.ndarray:
        """``a_plan + kv (v_plan - v) + kp (q_plan - q)`` at ``t`` (s), in rad/s^2, (nv,).

        Where ``model``'s configuration space is a vector space (``flat``,
        :func:`sampled_by_addition`) one compiled call writes it into ``out``
        (:func:`~controllers.online.single_step.kernels.plan_task`); else the plan is sampled on the
        model's Lie group (:meth:`sample`).
        """
        if flat:
            s = self.offset(t)
            kernels.plan_task(
                self.stage_starts, self.a, self.dq, self.vel, self.q0, s, q, v, kp, kv, out
            )
            return out
        q_p, v_p, a_p = self.sample(model, t)
        return a_p + kv * (v_p - v) + kp * pin.difference(model, q, q_p)


def tracking(model: pin.Model, s: Any, horizon: Any) -> tuple[tuple, bool, np.ndarray]:
    """What a tick tracking plans needs: ``((kp, kv), flat, out)``, its kernel compiled now.

    ``s`` holds ``tracking_kp`` (1/s^2) and ``tracking_kv`` (1/s) (a
    :class:`~controllers.LocalSettings`); ``flat`` is :func:`sampled_by_addition`; ``out`` the
    task's buffer (nv,). A plan at rest over ``horizon``'s stages is tracked once, so that the
    first tick with a plan pays no compilation (numba compiles the kernel, or loads it from
    its cache, in its first call: some hundred milliseconds in a fresh process); every plan,
    inline or from the worker, has the same array types as this one.
    """
    gains, flat, out = (
        (float(s.tracking_kp), float(s.tracking_kv)),
        sampled_by_addition(model),
        np.zeros(model.nv),
    )
    rest = (pin.neutral(model), np.zeros(model.nv))
    plan = JointPlan.from_stages(0.0, *rest, horizon.h, np.zeros((horizon.N, model.nv)), 0.0)
    plan.tracking_task(model, flat, *rest, 0.0, *gains, out)
    return gains, flat, out


def sampled_by_addition(model: pin.Model) -> bool:
    """Whether ``model``'s plans may be sampled by addition: ``integrate(q, dq) = q + dq``.

    True where every joint has as many coordinates as velocities (``nq == nv``: revolute,
    prismatic; a continuous joint's ``(cos, sin)`` or a free flyer's quaternion is not), the
    rule the rest of armguard uses for a configuration that is a vector of angles.
    """
    return model.nq == model.nv


class PlanRequest(NamedTuple):
    """What a plan is asked from: the measured state, the reference, the plan in use.

    Attributes:
        seq: Its number (the plan that answers it carries it).
        t: Time of the measured state (s).
        ahead: The plan starts this much later (s), from the state predicted then.
        q: Measured configuration (rad), (nq,).
        v: Measured velocity (rad/s), (nv,).
        task: What the plan tracks (:data:`~controllers.online.tick_tasks.ReferenceTask`): the
            controller's reference path, or the tool's or the joints' reference now.
        base: ``seq`` of the plan tracked now (the prediction follows it), or -1.
    """

    seq: int
    t: float
    ahead: float
    q: np.ndarray
    v: np.ndarray
    task: ReferenceTask
    base: int


def predicted(model: pin.Model, plan: JointPlan | None, q, v, t: float, ahead: float) -> tuple:
    """The state ``ahead`` s after ``(q, v)`` at ``t``: the measured one carried along ``plan``.

    The arm tracks the plan, so its error to the plan changes little over a few ticks: the
    prediction is the plan's own motion from ``t`` to ``t + ahead`` added to the measured state
    (without a plan covering that time, a constant velocity).
    """
    if ahead == 0.0:
        return np.array(q, dtype=float), np.array(v, dtype=float)
    if plan is None or not (plan.covers(t) and plan.covers(t + ahead)):
        return pin.integrate(model, q, v * ahead), np.array(v, dtype=float)
    q0, v0, _ = plan.sample(model, t)
    q1, v1, _ = plan.sample(model, t + ahead)
    return pin.integrate(model, q, pin.difference(model, q0, q1)), v + (v1 - v0)


def _stops(planner: Any, plan: JointPlan) -> Any:
    """The plan's stops, where the planner has the tick's stop verifier (else None)."""
    verifier = getattr(planner, "stop_verifier", None)
    if verifier is None:
        return None
    return plan_stops(verifier, plan_path(plan), plan.t0, planner.dt, planner.stop_count)


def plan_path(plan: JointPlan) -> Any:
    """The plan as a :class:`~avoidance.stops.JointPath` (its end velocity held after it)."""
    return JointPath.from_stages(
        plan.q0, plan.stage_starts, plan.dq, plan.vel, plan.a, plan.duration
    )


def answer(planner: Any, request: PlanRequest, plans: dict[int, JointPlan]) -> JointPlan | None:
    """The plan of ``request``: the state predicted, the reference carried to it, then planned.

    ``plans`` holds the plans made so far by number (the one in use among them); ``planner`` is
    a :class:`~controllers.online.horizon.qp.HorizonAvoidance`.
    """
    model, ahead = planner.model, request.ahead
    q1, v1 = predicted(model, plans.get(request.base), request.q, request.v, request.t, ahead)
    kwargs: dict[str, Any] = dict(t=request.t + ahead, requested=request.t, check=False)
    args: tuple = (q1, v1)
    task = request.task
    if isinstance(task, JointTask):  # the references carried to the plan's start
        qr, vr, ar = task
        kwargs.update(q_ref=pin.integrate(model, qr, vr * ahead), v_ref=vr, a_ref=ar)
    elif isinstance(task, ToolTask):
        x, xd, xdd = task
        args += (x + xd * ahead + 0.5 * xdd * ahead * ahead, xd + xdd * ahead, xdd)
    plan = planner.plan(*args, **kwargs)
    if plan is not None:
        plan = replace(plan, seq=request.seq, stops=_stops(planner, plan))
        plans[request.seq] = plan
        for old in [s for s in plans if s < request.base]:
            del plans[old]
    return plan
