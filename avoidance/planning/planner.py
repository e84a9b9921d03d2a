"""Global (off-line) avoidance: the whole joint trajectory is planned clear, then tracked.

The trajectory is planned before the motion starts (SPEC 5.2). Two methods, both returning a
:class:`~avoidance.planning.result.Plan` whose :class:`~avoidance.trajectory.JointTrajectory`
starts with the thesis's hold phase (the path start held for ``hold`` s) and then follows the
path: ``"global-clip"`` (:mod:`.clip`, the thesis's technique, the baseline) and
``"global-optimize"`` (:mod:`.optimize`, a sequential QP over the whole motion). The ``margin``
(m) covers the tracking error of the computed-torque loop.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from avoidance.geometry import Obstacle, Point, Wall, tool_point
from avoidance.paths import Path
from avoidance.planning.clip import plan_clip
from avoidance.planning.optimize import OptimizeSettings, SequentialQP
from avoidance.planning.result import METHODS, Plan
from robots.errors import InvalidParameter
from robots.robot import Robot
from robots.validate import as_scalar

__all__ = ["plan"]


def plan(
    robot: Robot,
    path: Path,
    obstacles: Sequence[Obstacle],
    *,
    method: str = "global-optimize",
    points: Sequence[Point] | None = None,
    dt: float = 1e-3,
    hold: float = 0.0,
    branch: str | None = None,
    q_start: np.ndarray | None = None,
    margin: float | None = None,
    settings: OptimizeSettings | None = None,
    geometry: str | Sequence[str] | None = None,
    self_collision: bool = False,
) -> Plan:
    """Plan a joint trajectory that follows ``path`` with ``points`` clear of ``obstacles``.

    Args:
        robot: The arm.
        path: The tool reference (world, m); its start is held for ``hold`` s first.
        obstacles: Walls, spheres and solids (:class:`~avoidance.Box`, ``Capsule``,
            ``Cylinder``, ``ConvexMesh``; ``"global-clip"``: walls only). Off-line planning
            knows the obstacles beforehand: a moving one is planned where it is at ``t = 0``
            (:meth:`~avoidance.geometry.Obstacle.still_at`; the on-line controllers are the
            answer to obstacles that move).
        method: ``"global-clip"`` or ``"global-optimize"``.
        points: Robot points kept clear (default: the tool point; none when ``geometry`` is
            given; given with it, both are kept clear).
        dt: Control period (s): the grid of the plan.
        hold: Time the path start is held before the motion (s).
        branch: IK branch for the thesis arms (default the thesis's).
        q_start: Initial guess of the start configuration, for arms solved numerically.
        margin: Planned clearance (m); default 0 for ``"global-clip"`` (the thesis),
            2e-5 for ``"global-optimize"``.
        settings: Tuning of ``"global-optimize"``.
        geometry: The robot's collision geometry (``"collision"`` or
            ``"capsules"``: all of it; or a list of its names), held by its bodies' capsules
            (:class:`~avoidance.collision.CapsulePairs`: smooth distances, which an SQP needs
            and the hulls' jumping vertices do not give); ``"global-optimize"`` only.
        self_collision: With ``geometry``, the capsules kept clear of each other too.

    Raises:
        InvalidParameter: bad arguments (unknown method, ``"global-clip"`` with other points
            than the tool point, ``dt <= 0``...).
        UnreachableError: the path leaves the workspace (IK).
        SingularTargetError: the path crosses a point where the IK is undetermined.
        PlanningError: ``"global-optimize"`` found no clear trajectory.
    """
    started = time.perf_counter()
    _check_method(method, points, geometry, self_collision)
    dt = as_scalar("dt", dt, low=0.0, high=0.1, low_open=True)
    hold = as_scalar("hold", hold, low=0.0)
    still = _still_obstacles(method, obstacles)
    if points is not None:
        points = list(points)
    else:  # the tool point, unless the geometry is kept clear instead
        points = [tool_point(robot)] if geometry is None else []
    if method == "global-clip":
        margin = 0.0 if margin is None else as_scalar("margin", margin, low=0.0)
        return plan_clip(robot, path, still, points, dt, hold, branch, q_start, margin, started)
    margin = 2e-5 if margin is None else as_scalar("margin", margin, low=0.0)
    settings = OptimizeSettings() if settings is None else settings
    if not isinstance(settings, OptimizeSettings):
        raise InvalidParameter("settings", settings, "an avoidance.OptimizeSettings")
    args = (robot, path, still, points, dt, hold, branch, q_start, margin, settings)
    qp = SequentialQP(*args, geometry=geometry, self_collision=bool(self_collision))
    return qp.run(started)


def _check_method(method: str, points: Any, geometry: Any, self_collision: bool) -> None:
    """The method exists, and ``geometry=`` (and ``self_collision``) go with it."""
    if method not in METHODS:
        raise InvalidParameter("method", method, " or ".join(repr(m) for m in METHODS))
    if geometry is not None and method != "global-optimize":
        raise InvalidParameter("geometry", geometry, "None for method='global-clip'")
    if self_collision and geometry is None:
        raise InvalidParameter("self_collision", self_collision, "False without geometry=")


def _still_obstacles(method: str, obstacles: Any) -> list[Obstacle]:
    """The obstacles as they stand at ``t = 0`` (off-line: as they are known when planning)."""
    given = list(obstacles)
    if not all(isinstance(o, Obstacle) for o in given):
        raise InvalidParameter(
            "obstacles", obstacles, "a list of avoidance obstacles (Wall, Sphere, Box, Capsule...)"
        )
    still = [o.still_at(0.0) for o in given]
    if method == "global-clip" and not all(isinstance(o, Wall) for o in still):
        raise InvalidParameter(
            "obstacles",
            obstacles,
            "walls only for 'global-clip' (the thesis's projection onto a wall; a path's "
            "projection out of a ball or a box jumps where the path crosses its middle): use "
            "method='global-optimize'",
        )
    return still
