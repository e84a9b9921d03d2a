"""The single-step QP's pieces: the ones its compiled kernels fill, and the tool's orientation.

:func:`single_step_pieces` declares the QP on this tick's joint accelerations ``a``: the task,
the null-space term and the regularisation as costs; the distance rows (barrier, next tick,
braking, the tightest of the three), the torque limits and the joint rows (position barrier,
next-tick velocity) as row families. They come back as a :class:`KernelPieces`, by name: the
compiled fill (:class:`~controllers.online.single_step.fill.FusedFill`) writes exactly these,
and every other piece (:func:`orientation_costs`) fills itself.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from avoidance.qp import Block, Soft, Tightest
from avoidance.qp.pieces import Cost, Rows
from avoidance.terms import (
    AccelerationTask,
    BrakingApproach,
    DistanceBarrier,
    GradientProjection,
    JointBarrier,
    NextTickDistance,
    NextTickVelocity,
    PairNames,
    Regularization,
    TorqueLimits,
)
from avoidance.terms.orientation import Orientation, OrientationTask
from controllers.online.settings import SingleStepSettings
from controllers.online.setup import Setup
from robots.errors import InvalidParameter
from robots.robot import Robot

__all__ = ["KernelPieces", "checked_orientation", "orientation_costs", "single_step_pieces"]


class KernelPieces(NamedTuple):
    """The single-step QP's pieces that the compiled kernels fill, by name.

    The assembly must list them first, in this order (``costs`` then the other pieces' costs,
    ``rows`` then theirs): :class:`FusedFill` checks it, and fills every other piece with its
    own numpy ``fill``.
    """

    task: Cost
    nullspace: Cost
    regularization: Cost
    distance: Rows
    torque: Rows
    joint_limits: Rows

    @property
    def costs(self) -> tuple[Cost, Cost, Cost]:
        """The cost terms, in the kernels' order."""
        return self.task, self.nullspace, self.regularization

    @property
    def rows(self) -> tuple[Rows, Rows, Rows]:
        """The row families, in the kernels' order (pairs, torques, joints)."""
        return self.distance, self.torque, self.joint_limits


def checked_orientation(orientation: Any) -> Orientation | None:
    """``orientation``, or an :class:`~robots.errors.InvalidParameter` if it is not one."""
    if orientation is not None and not isinstance(orientation, Orientation):
        raise InvalidParameter("orientation", orientation, "an avoidance.terms.Orientation or None")
    return orientation


def orientation_costs(robot: Robot, a: Block, orientation: Orientation | None) -> list:
    """The tool orientation cost on the acceleration ``a``; none without an ``orientation``.

    It comes after the kernels' own pieces, and fills itself with numpy.
    """
    if orientation is None:
        return []
    tool = robot.frame_id(robot.ee_frame)
    return [OrientationTask(a, robot.model, tool, orientation)]


def single_step_pieces(setup: Setup, s: SingleStepSettings, a: Block) -> KernelPieces:
    """The single-step QP's pieces on the acceleration ``a`` that its compiled kernels fill.

    The weights follow the cost ``1/2 x' P x``: the task's is 1/2 (``1/2 |J a - x*|^2``).
    """
    dt, joints = setup.dt, setup.robot.joint_names
    extra = () if setup.collision is None else setup.collision.labels()
    pairs = PairNames.of(setup.points, setup.obstacles, extra)
    tol, w = s.violation_tolerance, s.acceleration_slack_weight
    limit = setup.torque_limit
    torque_tol = tol * (1.0 + np.where(np.isfinite(limit), limit, 0.0))  # relative, N m
    near = {"safety": s.safety_distance}
    flat = setup.robot.model.nq == setup.robot.nv  # position limits apply
    null = {
        "gain": s.nullspace_gain,
        "damping": s.nullspace_damping,
        "projected": False,
        "posture_gain": s.posture_gain,
        "relaxed": True,
    }
    costs = [
        AccelerationTask(a, 0.5),
        GradientProjection([(a, None)], 0.5 * s.nullspace_weight, **null),
        Regularization([a], 0.5 * s.regularization),
    ]
    barrier = DistanceBarrier(pairs, a, s.barrier_gains, **near)
    next_tick = NextTickDistance(pairs, a, dt, **near)
    braking = BrakingApproach(pairs, a, s.braking_deceleration, s.braking_gain, **near)
    position = JointBarrier(
        a, joints, setup.q_min, setup.q_max, s.joint_barrier_gains, limited=flat
    )
    velocity = NextTickVelocity(a, joints, setup.v_max, dt)
    return KernelPieces(
        task=costs[0],
        nullspace=costs[1],
        regularization=costs[2],
        distance=Tightest(
            "distance", barrier, next_tick, braking, soft=Soft(1.0, 0.5 * w), tolerance=tol
        ),
        torque=TorqueLimits(a, setup.torque_limit, joints, tolerance=torque_tol),
        joint_limits=Tightest(
            "joint_limits", position, velocity, soft=Soft(1.0, 0.5e3 * w), tolerance=tol
        ),
    )
