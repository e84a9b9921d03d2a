"""``"global-clip"``: the thesis's global technique, the clipped path inverted on the grid.

The part of the Cartesian path that violates a wall is replaced by its projection on the wall
(plus ``margin``), IK on one branch gives the joint reference, and its velocity and
acceleration come from central differences on the control grid (SPEC 6.3), so the corners of
the clipped path carry their feed-forward as one-step impulses. Only the tool point is kept
clear; the arm needs a closed-form IK or is solved by numerical IK along the path.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from avoidance.geometry import Point, Wall, tool_point
from avoidance.joint_reference import JointReference, default_branch, ik_along, solve_ik
from avoidance.paths import Clipped, Path, thesis_reference
from avoidance.planning.clearance import trajectory_clearance
from avoidance.planning.result import Plan
from avoidance.trajectory import JointTrajectory, central_differences
from robots.errors import InvalidParameter
from robots.robot import Robot

__all__ = ["grid", "initial_configurations", "plan_clip"]


def grid(duration: float, dt: float) -> np.ndarray:
    """The control grid over ``duration`` (s) at ``dt`` (s)."""
    steps = round(duration / dt)
    return np.arange(steps + 1) * dt


def initial_configurations(
    robot: Robot,
    targets: np.ndarray,
    branch: str | None,
    q_start: np.ndarray | None,
    path: Path,
) -> np.ndarray:
    """Joint positions reaching ``targets`` (N, 3): closed-form IK if the arm has one."""
    if robot.analytic is not None and q_start is None:
        ref = JointReference(robot, path, branch=branch or default_branch(robot))
        return np.array([ref.position(p) for p in targets])
    q0 = robot.q0 if q_start is None else robot.check_configuration(q_start, "q_start")
    q0 = solve_ik(robot, targets[0], q0)
    return ik_along(robot, targets, q0)


def plan_clip(
    robot: Robot,
    path: Path,
    walls: Sequence[Wall],
    points: Sequence[Point],
    dt: float,
    hold: float,
    branch: str | None,
    q_start: np.ndarray | None,
    margin: float,
    started: float,
) -> Plan:
    """The ``"global-clip"`` plan (see the module docstring)."""
    tool = tool_point(robot)
    if any(p.frame != tool.frame or any(p.offset) for p in points):
        raise InvalidParameter(
            "points",
            [p.label for p in points],
            "only the tool point for 'global-clip' (the thesis's technique); "
            "use method='global-optimize' to keep other points clear",
        )
    radius = max(p.radius for p in points)
    reference = Clipped(thesis_reference(path, hold), walls, clearance=margin + radius)
    t = grid(reference.duration, dt)
    targets, _, _ = reference.sample_many(t)
    q = initial_configurations(robot, targets, branch, q_start, reference)
    v, a = central_differences(q, dt)
    traj = JointTrajectory(t, q, v, a)
    clearance = trajectory_clearance(robot, traj, walls, points)
    return Plan(traj, "global-clip", margin, time.perf_counter() - started, 0, clearance, "solved")
