"""What the look-ahead's task terms track at its knots, from the call's task.

:func:`knot_targets` turns the task (:mod:`~controllers.online.tick_tasks`) into the knots'
:class:`~avoidance.terms.tasks.TaskTargets`: a joint reference's errors decaying as its PD law
makes them, or the tool's reference (the controller's path sampled at the knots, or a
reference now carried along its rates) with the PD command now, the goals pushed clear of
the obstacles, and the tool's orientation where one is held.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from avoidance.terms.orientation import with_orientation
from avoidance.terms.tasks import (
    TaskTargets,
    capped,
    cartesian_targets,
    goals_clear_of,
    joint_targets,
)
from controllers.online.tick_tasks import JointTask, PathTask, ReferenceTask, ToolTask

if TYPE_CHECKING:
    from controllers.online.horizon.knots import Horizon

__all__ = ["knot_targets"]


def knot_targets(hz: Horizon, q, v, t, bias, displacements, task: ReferenceTask) -> TaskTargets:
    """What the task terms track this tick along ``hz``'s knots (:class:`TaskTargets`).

    ``bias`` (m/s^2, (3,)): the tool's acceleration at zero joint acceleration now;
    ``displacements`` (rad, (N, nv)): the linearisation point's, at the knots.
    """
    s, setup = hz.s, hz.setup
    if isinstance(task, JointTask):
        q_ref, v_ref, a_ref = task
        e0 = capped(pin.difference(hz.model, q, q_ref), s.max_joint_error)
        return joint_targets(
            e0,
            v_ref - v,
            v_ref,
            a_ref,
            setup.joint_kp,
            setup.joint_kv,
            hz.tau,
            hz._decay_joint,
        )
    J0, tool = hz.J[0, 0].copy(), hz.P[0, 0].copy()  # the buffers change next tick
    v_tool = J0 @ v
    (p0, v0, acc0), knots, speeds = _reference_at_knots(hz, t, task)
    raw = p0 - tool
    e0 = capped(raw, s.max_task_error)
    knots = knots - (raw - e0)  # a far reference is dragged to within the cap
    x_star = acc0 + setup.kv * (v0 - v_tool) + setup.kp * e0
    if s.horizon == 1:  # one knot: it follows the PD command x_star exactly
        tau = hz.tau[:, None]
        knots = tool + v_tool * tau + 0.5 * x_star * tau * tau
        speeds = v_tool + x_star * tau
    clearance = s.safety_distance + hz.tool_radius
    goals, speeds = goals_clear_of(knots, speeds, setup.obstacles, t + hz.tau, clearance)
    targets = cartesian_targets(
        tool,
        J0,
        bias,
        setup.axis_weights,
        x_star,
        hz.P[1:, 0].copy(),
        hz.J[1:, 0].copy(),
        displacements,
        goals,
        speeds,
        p0,
    )
    if hz.orientation is None:
        return targets
    times = t + np.concatenate([[0.0], hz.tau])
    frames = (hz.R, hz.Jw, hz._drift, v, times, displacements)
    return with_orientation(targets, hz.orientation, *frames)  # it copies what it keeps


def _reference_at_knots(hz: Horizon, t: float, task: ToolTask | PathTask) -> tuple:
    """Tool reference now ``(p, v, a)``, and its positions and velocities at the knots."""
    if isinstance(task, PathTask):
        ref = hz.setup.reference
        now = ref.sample(t)
        rows = [ref.sample(t + tk) for tk in hz.tau]
        return now, np.array([r[0] for r in rows]), np.array([r[1] for r in rows])
    x_ref, xd_ref, xdd_ref = task
    tau = hz.tau[:, None]
    knots = x_ref + xd_ref * tau + 0.5 * xdd_ref * tau * tau
    return (x_ref, xd_ref, xdd_ref), knots, xd_ref + xdd_ref * tau
