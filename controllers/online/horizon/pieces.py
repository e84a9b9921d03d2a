"""The look-ahead QP's pieces: its cost terms and row families, in row order.

:func:`horizon_pieces` lays out :class:`~controllers.online.horizon.qp.HorizonAvoidance`'s QP on
a :class:`~controllers.online.horizon.knots.Horizon`'s variables (a subclass may add to them through
its ``pieces()``).
"""

from __future__ import annotations

import numpy as np

from avoidance.qp import Soft
from avoidance.terms import (
    AccelerationTask,
    DistanceBarrier,
    DoubleIntegrator,
    GradientProjection,
    JointBarrier,
    JointPositionBounds,
    JointVelocityBounds,
    KnotDistance,
    KnotTracking,
    NextTickDistance,
    PairNames,
    PlanTorque,
    Regularization,
    Smoothing,
    TerminalBraking,
    TorqueLimits,
)
from controllers.online.horizon.knots import Horizon
from controllers.online.settings import LocalSettings
from controllers.online.setup import Setup

__all__ = ["horizon_pieces"]


def horizon_pieces(hz: Horizon, setup: Setup, s: LocalSettings) -> tuple[list, list]:
    """The cost terms and row families of the horizon QP on ``hz``'s variables, in row order."""
    dt, limit = setup.dt, setup.torque_limit
    a0, a, dq, vel = hz.a[0], hz.a, hz.dq, hz.vel
    geometry = () if setup.collision is None else tuple(setup.collision.labels())
    pairs = PairNames.of(setup.points, setup.obstacles, geometry)
    joints = setup.robot.joint_names
    stages = list(zip(a, [None, *vel[:-1]], strict=True))  # the first stage's v is measured
    over_tick = s.check_tolerance * 2.0 / (dt * dt)  # a miss of m (rad) over one tick
    near = {"safety": s.safety_distance, "tolerance": over_tick}
    wall_soft = Soft(1.0 / np.prod(s.barrier_gains), s.slack_weight)  # rows in metres
    tick_soft = Soft(0.5 * dt * dt, s.slack_weight)
    joint_soft = Soft(1.0 / np.prod(s.joint_barrier_gains), s.slack_weight)  # in rad
    torque_tol = s.torque_tolerance * (1.0 + np.where(np.isfinite(limit), limit, 0.0))
    plan_limit = np.tile(limit * s.plan_torque_fraction, (hz.N - 1, 1))  # a reserve
    null = {
        "gain": s.nullspace_gain,
        "damping": s.nullspace_damping,
        "task_damping": s.task_damping,
    }
    costs = [
        AccelerationTask(a0, s.acceleration_weight),
        KnotTracking(dq, vel, hz.knot_weight, s.velocity_weight),
        Smoothing(a0, s.smoothing_weight),
        GradientProjection(stages, hz.stage_weight * s.nullspace_weight, **null),
        Regularization(a, hz.stage_weight * s.regularization),
    ]
    rows = [
        DoubleIntegrator(a, dq, vel, hz.h, joints),
        KnotDistance(pairs, dq),
        TerminalBraking(pairs, dq[-1], vel[-1], s.braking_time, s.activation_distance),
        DistanceBarrier(pairs, a0, s.barrier_gains, soft=wall_soft, **near),
        NextTickDistance(pairs, a0, dt, soft=tick_soft, **near),
        TorqueLimits(a0, limit, joints, tolerance=torque_tol),
        PlanTorque(a[1:], vel[:-1], dq[:-1], plan_limit, joints),
        JointBarrier(
            a0,
            joints,
            setup.q_min,
            setup.q_max,
            s.joint_barrier_gains,
            soft=joint_soft,
            tolerance=over_tick,
        ),
        JointPositionBounds(dq, joints, setup.q_min, setup.q_max),
        JointVelocityBounds(vel, joints, setup.v_max),
    ]
    return costs, rows
