"""What both on-line controllers are built from: the arguments they share, checked once.

:class:`Setup` holds the robot, the obstacles and checked points, the task (gains, axes, the
reference path), the control period and the limits the rows enforce (:func:`arm_limits`), as one
frozen value; :meth:`Setup.check` turns the constructor's arguments into it or raises
:class:`~robots.errors.InvalidParameter` naming the first bad one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from avoidance.collision import CapsulePairs, CollisionPairs
from avoidance.geometry import Obstacle, Point, tool_point
from avoidance.paths import Path
from robots.errors import InvalidParameter
from robots.robot import Robot
from robots.validate import as_scalar

__all__ = ["Setup", "arm_limits"]


@dataclass(frozen=True)
class Setup:
    """The shared arguments of the on-line controllers (see :meth:`check`).

    Attributes:
        robot: The arm; its model is the controller's model.
        obstacles: Walls and spheres, possibly moving.
        points: The robot points kept clear (default the tool point).
        kp: Cartesian position gain (1/s^2), (3,).
        kv: Cartesian velocity gain (1/s), (3,).
        dt: Control period (s).
        reference: The tool reference path, or None.
        task_axes: World axes of the tool the task tracks.
        axis_weights: 1 on the task axes, 0 elsewhere, (3,).
        joint_kp: Joint-space task gain (1/s^2), (nv,).
        joint_kv: Joint-space task damping (1/s), (nv,).
        torque_limit: (N m), (nv,), ``inf`` where there is none.
        q_min: Joint position limits (rad), (nv,), ``inf`` where there is none.
        q_max: Likewise.
        v_max: Joint velocity limits (rad/s), (nv,).
        strict: Raise instead of falling back.
        collision: The robot's collision geometry against the obstacles (and itself), whose
            pairs follow the points' (:class:`~avoidance.collision.CollisionPairs` or
            :class:`~avoidance.collision.CapsulePairs`), or None.
    """

    robot: Robot
    obstacles: tuple[Obstacle, ...]
    points: tuple[Point, ...]
    kp: np.ndarray
    kv: np.ndarray
    dt: float
    reference: Path | None
    task_axes: tuple[int, ...]
    axis_weights: np.ndarray
    joint_kp: np.ndarray
    joint_kv: np.ndarray
    torque_limit: np.ndarray
    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    strict: bool
    collision: CollisionPairs | CapsulePairs | None = None

    @classmethod
    def check(
        cls,
        robot: Robot,
        *,
        obstacles: Sequence[Obstacle],
        points: Sequence[Point] | None = None,
        kp: Any,
        kv: Any = None,
        dt: Any = 1e-3,
        reference: Path | None = None,
        task_axes: Sequence[int] | None = None,
        torque_limit: Any = None,
        joint_kp: Any = None,
        joint_kv: Any = None,
        strict: bool = False,
        geometry: str | Sequence[str] | None = None,
        self_collision: bool = False,
        reach: float = 0.15,
        look_ahead: float = 0.1,
    ) -> Setup:
        """The on-line controllers' shared arguments, checked: their meaning and defaults, once.

        Every form's signature takes them with these defaults (a test checks).

        Args:
            robot: The arm; its model is the controller's model.
            obstacles: What the arm keeps clear of (any :class:`~avoidance.geometry.Obstacle`:
                walls, spheres, boxes, capsules...), possibly moving.
            points: Robot points kept clear (default the tool point, the thesis's choice;
                ``[]`` with ``geometry``).
            kp: Cartesian position gain (1/s^2), scalar or per world axis (3,).
            kv: Cartesian velocity gain (1/s), scalar or (3,); default ``2 sqrt(kp)``.
            dt: Control period (s), in (0, 0.1].
            reference: The tool reference path (world, m), sampled when ``torque`` is called
                without ``x_ref``; or None.
            task_axes: World axes of the tool position tracked (indices into x, y, z;
                default all three; ``(1, 2)`` is the CRS arm's redundant 2-D task).
            torque_limit: Torque bound (N m), scalar or (nv,); default the model's effort
                limits (``inf`` or 0 in the model means none).
            joint_kp: Gain of a joint-space reference (``q_ref``) (1/s^2), scalar or (nv,);
                default the Cartesian gain's mean.
            joint_kv: Its damping (1/s); default ``2 sqrt(joint_kp)``, or the Cartesian one's
                mean.
            strict: Raise :class:`~robots.errors.SolverFailure` instead of falling back.
            geometry: The URDF's collision geometry kept clear too: ``"collision"`` (every
                geometry, as convex hulls, :class:`~avoidance.collision.CollisionPairs`) or a
                list of their names; ``"capsules"`` (every body as a capsule that holds its
                geometry, cheaper a tick, :class:`~avoidance.collision.CapsulePairs`); None:
                the points only.
            self_collision: Keep those geometries clear of each other too.
            reach: The geometry's broad phase (m): pairs farther apart are not computed.
            look_ahead: The hulls' witnesses are taken this far ahead (s).

        Raises:
            InvalidParameter: the first bad argument, named.
        """
        obstacles = _checked_obstacles(obstacles)
        if reference is not None and not isinstance(reference, Path):
            raise InvalidParameter("reference", reference, "an avoidance.Path or None")
        dt = as_scalar("dt", dt, low=0.0, high=0.1, low_open=True)
        kp = _gain("kp", kp, 3, _CARTESIAN)
        kv = 2.0 * np.sqrt(kp) if kv is None else _gain("kv", kv, 3, _CARTESIAN)
        jkp, jkv = _joint_gains(robot.nv, kp, kv, joint_kp, joint_kv)
        axes, weights = _task_axes(task_axes)
        pts = tuple(points) if points is not None else (tool_point(robot),)
        limits = arm_limits(robot, torque_limit)
        gains = (kp, kv, dt, reference, axes, weights, jkp, jkv)
        collision = _collision(robot, obstacles, geometry, self_collision, reach, look_ahead)
        return cls(robot, obstacles, pts, *gains, *limits, bool(strict), collision)


_CARTESIAN = "a positive finite scalar or a (3,) vector (Cartesian axes)"


def _checked_obstacles(obstacles: Sequence[Obstacle]) -> tuple[Obstacle, ...]:
    obstacles = tuple(obstacles)
    for i, ob in enumerate(obstacles):
        if not isinstance(ob, Obstacle):
            raise InvalidParameter(f"obstacles[{i}]", ob, "an avoidance obstacle (Wall, Box...)")
    return obstacles


def _joint_gains(
    n: int, kp: np.ndarray, kv: np.ndarray, joint_kp: Any, joint_kv: Any
) -> tuple[np.ndarray, np.ndarray]:
    """The joint task's gain (1/s^2) and damping (1/s), (n,): given, or from the Cartesian ones."""
    valid = f"a positive finite scalar or a ({n},) vector"
    if joint_kp is None:
        jkp = np.full(n, float(kp.mean()))
    else:
        jkp = _gain("joint_kp", joint_kp, n, valid)
    if joint_kv is None:
        jkv = 2.0 * np.sqrt(jkp) if joint_kp is not None else np.full(n, float(kv.mean()))
    else:
        jkv = _gain("joint_kv", joint_kv, n, valid)
    return jkp, jkv


def _task_axes(task_axes: Sequence[int] | None) -> tuple[tuple[int, ...], np.ndarray]:
    """The tracked world axes and their weights (1 on them, 0 elsewhere, (3,))."""
    axes = (0, 1, 2) if task_axes is None else tuple(task_axes)
    if not axes or any(a not in (0, 1, 2) for a in axes) or len(set(axes)) != len(axes):
        raise InvalidParameter("task_axes", task_axes, "distinct indices among 0, 1, 2")
    weights = np.zeros(3)
    weights[list(axes)] = 1.0
    return axes, weights


def _collision(
    robot: Robot,
    obstacles: tuple[Obstacle, ...],
    geometry: str | Sequence[str] | None,
    self_collision: bool,
    reach: float,
    look_ahead: float,
) -> CollisionPairs | CapsulePairs | None:
    """The collision geometry's pairs (:meth:`Setup.check`'s ``geometry``), or None."""
    if geometry is None:
        if self_collision:
            raise InvalidParameter("self_collision", self_collision, "False without geometry=")
        return None
    own = bool(self_collision)
    if isinstance(geometry, str) and geometry == "capsules":
        return CapsulePairs(robot, obstacles, self_collision=own, reach=reach)
    return CollisionPairs(
        robot, obstacles, geometry, self_collision=own, reach=reach, look_ahead=look_ahead
    )


def _gain(name: str, value: Any, size: int, valid: str) -> np.ndarray:
    array = np.asarray(value, dtype=float) if not isinstance(value, (str, bytes)) else None
    if array is None or array.ndim > 1 or (array.ndim == 1 and array.shape != (size,)):
        raise InvalidParameter(name, value, valid)
    vec = np.broadcast_to(array, (size,)).astype(float)
    if not np.all(np.isfinite(vec)) or np.any(vec <= 0.0):
        raise InvalidParameter(name, value, valid)
    return vec.copy()


def arm_limits(
    robot: Robot, torque_limit: Any = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The limits the controllers enforce: torque (N m), joint position (rad), velocity (rad/s).

    Args:
        robot: The arm; its URDF limits are the defaults (non-positive or absent: none).
        torque_limit: Override of the torque limits, a positive scalar or (nv,).

    Returns:
        ``(torque_limit, q_min, q_max, v_max)``, each (nv,), ``inf`` where there is no limit
        (and no position limits for a model whose nq differs from nv).
    """
    n = robot.nv
    if torque_limit is None:
        lim = np.array(robot.effort_limit, dtype=float)
        lim[~np.isfinite(lim) | (lim <= 0.0)] = np.inf
    else:
        text = isinstance(torque_limit, (str, bytes))
        lim = None if text else np.asarray(torque_limit, dtype=float)
        if lim is None or lim.ndim > 1 or (lim.ndim == 1 and lim.shape != (n,)):
            raise InvalidParameter(
                "torque_limit", torque_limit, f"a positive scalar or ({n},) vector (N m)"
            )
        lim = np.broadcast_to(lim, (n,)).astype(float)
        if np.any(np.isnan(lim)) or np.any(lim <= 0.0):
            raise InvalidParameter("torque_limit", torque_limit, "positive values (N m)")
    model = robot.model
    flat = model.nq == n
    lo = np.array(model.lowerPositionLimit) if flat else np.full(n, -np.inf)
    hi = np.array(model.upperPositionLimit) if flat else np.full(n, np.inf)
    q_min = np.where(np.abs(lo) < 1e9, lo, -np.inf)
    q_max = np.where(np.abs(hi) < 1e9, hi, np.inf)
    vel = np.array(robot.velocity_limit, dtype=float)
    v_max = np.where(np.isfinite(vel) & (vel > 0.0), vel, np.inf)
    return lim, q_min, q_max, v_max
