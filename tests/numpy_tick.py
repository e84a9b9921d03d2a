"""The single-step tick's state computed with numpy, not the kernels: the pieces' test oracle.

:func:`numpy_state` is what :meth:`controllers.online.single_step.fill.FusedFill.qp` fills from, in
the form the pieces' own ``fill`` reads; ``tests/test_pieces.py`` fills the assembly from it and
compares with the kernels' data. Test-only: it lives here, not in the package (issue 34).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from avoidance.qp.tick_state import TickState
from avoidance.qp.workspace import OSQP_INFINITY
from avoidance.terms.formulas import joint_barrier_lower, joint_barrier_upper
from avoidance.terms.nullspace import clearance_gradient
from avoidance.terms.pairs import Braking, pair_terms
from avoidance.terms.tasks import TaskTargets
from controllers.online.single_step import kernels


def joint_acceleration_bounds(q, v, fill, s) -> tuple:
    """The joint rows' acceleration bounds (rad/s^2), ``(lo, hi)`` each (nv,), with numpy.

    What :func:`~controllers.online.single_step.kernels.joint_bounds` computes, for the tests'
    state.
    """
    q_min, q_max, v_max = fill.limits
    dt = fill.setup.dt
    lo, hi = (-v_max - v) / dt, (v_max - v) / dt
    if fill.flat:
        b0, b1 = s.joint_barrier_gains
        low = np.minimum(joint_barrier_lower(q, v, q_min, b0, b1), hi)  # the velocity row
        high = np.maximum(joint_barrier_upper(q, v, q_max, b0, b1), lo)  # caps the barrier
        lo, hi = np.maximum(lo, low), np.minimum(hi, high)
    return np.maximum(lo, -OSQP_INFINITY), np.minimum(hi, OSQP_INFINITY)


def numpy_state(ctl, q: np.ndarray, v: np.ndarray, t: float, cart: tuple) -> TickState:
    """The single-step pieces' state at ``(q, v, t)``, computed with numpy, not the kernels.

    What :meth:`FusedFill.qp` fills from, in the form the pieces' own ``fill`` reads
    (``state.pairs``, ``state.task``, ``state.M``...): the tests fill the assembly from it and
    compare with the kernels' data. ``ctl`` is a :class:`~controllers.SingleStepAvoidance`;
    ``cart`` the tool reference ``(x_ref, xd_ref, xdd_ref)`` (m, m/s, m/s^2).
    """
    s, fr, setup, fill = ctl.s, ctl.frames, ctl.setup, ctl.fill
    model, data = ctl.model, ctl.data
    fr.update(q, v, kernels)
    M = pin.crba(model, data, q).copy()
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.nonLinearEffects(model, data, q, v).copy()
    joints = joint_acceleration_bounds(q, v, fill, s)
    rows = fr.point_frames
    pairs = pair_terms(
        fr.P[rows],
        fr.Jp[rows],
        fr.B[rows],
        v,
        fr.radii,
        setup.obstacles,
        t,
        activation=s.activation_distance,
        look_ahead=s.activation_time,
        half_inverse_b=0.5 / fill.pc["brake_b"][0],
        braking=Braking(
            M, h, *fill.torque_bounds, *fill.pc[["brake_b", "brake_share"]][0], *joints
        ),
    )
    x_ref, xd_ref, xdd_ref = cart
    J0, tool = fr.Jp[0], fr.P[0]
    x_star = xdd_ref + setup.kv * (xd_ref - J0 @ v) + setup.kp * (x_ref - tool)
    weights = setup.axis_weights * setup.axis_weights
    error = float(np.linalg.norm((x_ref - tool) * setup.axis_weights))
    empty = np.zeros((0, 3, ctl.n))
    task = TaskTargets(
        J0.copy(),
        weights,
        x_star - fr.B[0],
        empty,
        np.zeros((0, 3)),
        np.zeros((0, 3)),
        error,
        x_ref,
    )
    gradient = clearance_gradient(pairs.d, pairs.rows, s.influence_distance)
    posture = pin.difference(model, q, ctl.posture) if ctl.posture is not None else 0.0 * v
    return TickState(
        q=q,
        v=v,
        t=t,
        M=M,
        h=h,
        pairs=pairs,
        task=task,
        a_applied=None,
        clearance_gradients=gradient[None],
        posture_error=posture,
    )
