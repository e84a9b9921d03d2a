r"""The task terms: the tool (or the joints) tracking the reference, now and along the horizon.

The tick's ``state.task`` (:class:`TaskTargets`) says what is tracked, in task space (the task
axes of the tool position, or every joint): a Jacobian ``J`` (m, nv), per-axis weights ``w``
and the target of ``J a`` now; for a horizon, the targets of ``J_k delta_k`` and ``J_k v_k``
at every knot. :func:`cartesian_targets` and :func:`joint_targets` build it from a PD law.

- :class:`AccelerationTask`: ``weight * |W^(1/2) (J a_0 - target)|^2`` on the applied
  acceleration; the relaxed fallback keeps it;
- :class:`KnotTracking`: at every knot ``k``, ``w_k |W^(1/2) (J_k delta_k - p_k)|^2 +
  w_k c_v |W^(1/2) (J_k v_k - s_k)|^2``: positions and velocities along the reference.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from avoidance.geometry import Obstacle
from avoidance.qp.pieces import Cost
from avoidance.qp.tick_state import TickState
from avoidance.qp.variables import Block

__all__ = [
    "AccelerationTask",
    "KnotTracking",
    "TaskTargets",
    "capped",
    "cartesian_targets",
    "goals_clear_of",
    "joint_targets",
    "pd_decay",
]


@dataclass(frozen=True)
class TaskTargets:
    """What the task terms track this tick (m task rows, N knots).

    Attributes:
        jacobian: The task Jacobian now, (m, nv).
        weights: Per task row (0 or 1 on the tool's axes), (m,).
        acceleration: The target of ``J a_0`` (m/s^2 or rad/s^2), (m,).
        knot_jacobians: The task Jacobian at every knot, (N, m, nv).
        knot_positions: The target of ``J_k delta_k``, (N, m).
        knot_velocities: The target of ``J_k v_k``, (N, m).
        error: The task error now (m or rad), for diagnostics.
        reference: The tool reference now (m), (3,), or None for a joint task.
    """

    jacobian: np.ndarray
    weights: np.ndarray
    acceleration: np.ndarray
    knot_jacobians: np.ndarray
    knot_positions: np.ndarray
    knot_velocities: np.ndarray
    error: float
    reference: np.ndarray | None = None


def capped(x: np.ndarray, cap: float) -> np.ndarray:
    """``x`` scaled down to norm ``cap`` if longer (a saturated error)."""
    norm = float(np.linalg.norm(x))
    return x * (cap / norm) if norm > cap else x


def goals_clear_of(
    goals: np.ndarray,
    speeds: np.ndarray,
    obstacles: Sequence[Obstacle],
    times: np.ndarray,
    clearance: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Knot goals of the tool (m), (N, 3), moved out of the obstacles by ``clearance`` (m).

    For one wall this is the exact projection, the thesis's clipped path at the knots; a moved
    goal loses the normal part of its velocity (m/s), (N, 3). The hard rows then bind only
    where the dynamics make them, which keeps the QP well conditioned (a goal inside a wall
    makes the rows carry large multipliers).
    """
    if not obstacles:
        return goals, speeds
    goals, speeds = goals.copy(), speeds.copy()
    for ob in obstacles:
        d, g = ob.distance_field(goals[:, None, :], times)
        push = np.maximum(clearance - d[:, 0], 0.0)
        goals += push[:, None] * g[:, 0]
        moved = push > 0.0
        normal = np.einsum("kc,kc->k", speeds, g[:, 0])
        speeds -= (moved * normal)[:, None] * g[:, 0]
    return goals, speeds


def pd_decay(kp: np.ndarray, kv: np.ndarray, times: np.ndarray) -> np.ndarray:
    """The PD error decay ``[e, e_dot](t) = Phi(t) [e0, e_dot0]`` per axis: (K, axes, 2, 2)."""
    out = np.zeros((len(times), len(kp), 2, 2))
    for i, (p, d) in enumerate(zip(kp, kv, strict=True)):
        F = np.array([[0.0, 1.0], [-p, -d]])
        for k, tk in enumerate(times):
            out[k, i] = scipy.linalg.expm(F * tk)
    return out


def joint_targets(
    e0: np.ndarray,
    v_err: np.ndarray,
    v_ref: np.ndarray,
    a_ref: np.ndarray,
    kp: np.ndarray,
    kv: np.ndarray,
    times: np.ndarray,
    decay: np.ndarray,
) -> TaskTargets:
    """A joint task: ``a* = a_ref + kv (v_ref - v) + kp e0`` now; the PD decay at the knots.

    Args:
        e0: The (saturated) joint error ``q_ref - q`` (rad), (nv,).
        v_err: ``v_ref - v`` (rad/s), (nv,).
        v_ref: The reference velocity (rad/s), (nv,).
        a_ref: The reference acceleration (rad/s^2), (nv,).
        kp: Joint position gains (1/s^2), (nv,).
        kv: Joint velocity gains (1/s), (nv,).
        times: The knots' times from now (s), (N,).
        decay: :func:`pd_decay` of the gains at ``times``.
    """
    n = e0.shape[0]
    eye = np.eye(n)
    tk = times[:, None]
    e = decay[:, :, 0, 0] * e0 + decay[:, :, 0, 1] * v_err
    e_dot = decay[:, :, 1, 0] * e0 + decay[:, :, 1, 1] * v_err
    positions = e0 + v_ref * tk + 0.5 * a_ref * tk * tk - e
    velocities = v_ref + a_ref * tk - e_dot
    a_star = a_ref + kv * v_err + kp * e0
    jacobians = np.broadcast_to(eye, (len(times), n, n))
    error = float(np.linalg.norm(e0))
    return TaskTargets(eye, np.ones(n), a_star, jacobians, positions, velocities, error)


def cartesian_targets(
    tool: np.ndarray,
    jacobian: np.ndarray,
    bias: np.ndarray,
    axis_weights: np.ndarray,
    x_star: np.ndarray,
    knot_tools: np.ndarray,
    knot_jacobians: np.ndarray,
    plan: np.ndarray,
    goals: np.ndarray,
    speeds: np.ndarray,
    reference: np.ndarray,
) -> TaskTargets:
    """A Cartesian task on the tool point: ``J a + Jdot v = x*`` now; goals at the knots.

    Args:
        tool: The tool's position now (m), (3,).
        jacobian: Its Jacobian (m/rad), (3, nv).
        bias: Its acceleration at zero joint acceleration (m/s^2), (3,).
        axis_weights: 1 on the task axes, 0 elsewhere, (3,).
        x_star: The PD law's tool acceleration (m/s^2), (3,).
        knot_tools: The tool at the plan's knots (m), (N, 3).
        knot_jacobians: Its Jacobians there (m/rad), (N, 3, nv).
        plan: The plan's displacements at the knots (rad), (N, nv).
        goals: The tool's goals at the knots (m), (N, 3).
        speeds: Its velocities there (m/s), (N, 3).
        reference: The tool reference now (m), (3,).
    """
    linearised = knot_tools - np.einsum("kij,kj->ki", knot_jacobians, plan)
    error = float(np.linalg.norm((tool - reference) * axis_weights))
    positions = goals - linearised
    return TaskTargets(
        jacobian, axis_weights, x_star - bias, knot_jacobians, positions, speeds, error, reference
    )


class AccelerationTask(Cost):
    """``weight |W^(1/2) (J a - target)|^2`` on the applied acceleration ``block``.

    Reads ``state.task`` (:class:`TaskTargets`).
    """

    name = "task"
    relaxed = True

    def __init__(self, block: Block, weight: float) -> None:
        self.block, self.weight = block, float(weight)

    def blocks(self) -> list[tuple[Block, Block]]:
        """The applied acceleration's block."""
        return [(self.block, self.block)]

    def fill(self, state: TickState, H: np.ndarray, q: np.ndarray) -> None:
        """Its Hessian and linear term."""
        task, s, w2 = state.task, self.block.slice, 2.0 * self.weight
        WJ = task.weights[:, None] * task.jacobian
        H[s, s] += w2 * (task.jacobian.T @ WJ)
        q[s] -= w2 * (WJ.T @ task.acceleration)


class KnotTracking(Cost):
    """The knots' task positions and velocities tracking ``state.task``'s targets.

    Args:
        displacements: Blocks ``dq1 .. dqN``.
        velocities: Blocks ``v1 .. vN``.
        weights: ``w_k`` per knot ((m or rad)^-2), (N,).
        velocity_weight: ``c_v`` (s^2).
    """

    name = "knot_tracking"

    def __init__(
        self,
        displacements: Sequence[Block],
        velocities: Sequence[Block],
        weights: np.ndarray,
        velocity_weight: float,
    ) -> None:
        self.dq, self.v = list(displacements), list(velocities)
        self.weights, self.velocity_weight = np.asarray(weights, float), float(velocity_weight)

    def blocks(self) -> list[tuple[Block, Block]]:
        """Every knot's displacement and velocity block."""
        return [(b, b) for b in self.dq] + [(b, b) for b in self.v]

    def fill(self, state: TickState, H: np.ndarray, q: np.ndarray) -> None:
        """Per knot, both terms."""
        task = state.task
        w = task.weights
        for k, (dq, v) in enumerate(zip(self.dq, self.v, strict=True)):
            J = task.knot_jacobians[k]
            WJ = w[:, None] * J
            JWJ = J.T @ WJ
            wk = self.weights[k]
            wv = wk * self.velocity_weight
            H[dq.slice, dq.slice] += 2.0 * wk * JWJ
            q[dq.slice] -= 2.0 * wk * (WJ.T @ task.knot_positions[k])
            H[v.slice, v.slice] += 2.0 * wv * JWJ
            q[v.slice] -= 2.0 * wv * (WJ.T @ task.knot_velocities[k])
