"""The single-step QP's data, filled in place every tick by the compiled kernels.

:class:`FusedFill` holds what the kernels of :mod:`controllers.online.single_step.kernels` need,
fixed once (their constants as named records, views of the assembly's buffers, the limits), and
runs them: :meth:`~FusedFill.pairs` (every pair's terms, :mod:`.pair_terms`, and its row bound),
:meth:`~FusedFill.qp` (cost, torque and joint rows, the constraint matrix) and
:meth:`~FusedFill.finish` (the torque of the accepted solution and its binding rows). The rows,
their names, tolerances and the fallback are the assembly's (declared by the pieces); only the
filling is fused, for speed.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from avoidance.qp.assembly import BINDING, Assembly
from avoidance.qp.tick_state import TickState
from avoidance.qp.workspace import OSQP_INFINITY
from avoidance.terms.braking import braking_scratch_shape
from avoidance.terms.formulas import braking_peak
from controllers.online.frames import PointFrames
from controllers.online.settings import SingleStepSettings
from controllers.online.setup import Setup
from controllers.online.single_step import kernels
from controllers.online.single_step.pair_terms import TickPairs
from controllers.online.single_step.pieces import KernelPieces
from controllers.online.tick_tasks import JointTask, PlanAcceleration, TickTask

__all__ = ["FusedFill"]


def _others(listed, kernels) -> list:
    """The pieces of ``listed`` that are not ``kernels``' (which must come first, in order)."""
    head = listed[: len(kernels)]
    if len(head) != len(kernels) or any(a is not b for a, b in zip(head, kernels, strict=True)):
        raise AssertionError("the single-step QP does not list the kernels' pieces first")
    return [piece for piece in listed if not any(piece is k for k in kernels)]


def _record(dtype: np.dtype, **values: float) -> np.ndarray:
    """A one-element record array of ``dtype`` with its fields set by name."""
    out = np.zeros(1, dtype=dtype)
    for name, value in values.items():
        out[name] = value
    return out


def _kernel_constants(s: SingleStepSettings, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The kernels' constants as their named records: the pairs' and the QP's."""
    a0, a1 = s.barrier_gains
    b, w = s.braking_deceleration, s.nullspace_weight
    pc = _record(
        kernels.PAIR_CONSTANTS,
        c0=a0 * a1,
        c1=a0 + a1,
        dt=dt,
        safety=s.safety_distance,
        brake_b=b,
        brake_share=s.braking_share / braking_peak(a0 * a1, a0 + a1),
        brake_k=s.braking_gain,
        look_ahead=s.activation_time,
        activation=s.activation_distance,
    )
    qc = _record(
        kernels.QP_CONSTANTS,
        w_damp=w * s.nullspace_damping,
        w_grad=w * s.nullspace_gain,
        w_posture=w * s.posture_gain,
        influence=s.influence_distance,
        b0=s.joint_barrier_gains[0],
        b1=s.joint_barrier_gains[1],
        inv_dt=1.0 / dt,
        binding=BINDING,
    )
    return pc, qc


class FusedFill:
    """The kernels' data for one controller (see the module docstring).

    Args:
        assembly: The single-step QP (its buffers are written in place).
        kernels: Its pieces the kernels fill (the assembly's first, in order).
        frames: The controller's point frames.
        setup: The controller's arguments.
        s: Its settings.

    Attributes:
        state: Per pair, 0 off, 1 row on, 2 binding (after :meth:`finish`), int8.
        data: What OSQP's update takes, ``(q, l, u, Px, Ax)``: the assembly's buffers.
    """

    def __init__(
        self,
        assembly: Assembly,
        kernels: KernelPieces,
        frames: PointFrames,
        setup: Setup,
        s: SingleStepSettings,
    ) -> None:
        self.asm, self.frames, self.setup = assembly, frames, setup
        self.kernels = kernels
        self.terms = terms = TickPairs(frames, setup)
        n, self.point_pairs, Pn = setup.robot.nv, terms.point_pairs, terms.count
        self.n, self.n_pairs = n, Pn
        self._layout(assembly, n, Pn)
        self.data = (
            assembly.linear,
            assembly.lower,
            assembly.upper,
            assembly.P.data,
            assembly.A.data,
        )
        assembly.lower[:Pn], assembly.upper[:Pn] = -OSQP_INFINITY, OSQP_INFINITY
        self.p_rows = assembly.P.indices.astype(np.int64)
        self.p_cols = np.repeat(np.arange(n), np.diff(assembly.P.indptr)).astype(np.int64)
        diag = (self.p_rows == self.p_cols).astype(float)
        self.p_reg = (s.nullspace_weight + s.regularization) * diag  # the constant diagonal
        self.Px_joint = (1.0 + s.nullspace_weight + s.regularization) * diag
        self.state = np.zeros(Pn, dtype=np.int8)
        self.gJ, self.d, self.dd, self.ddd = terms.gJ, terms.d, terms.dd, terms.ddd
        self.brake = np.zeros(Pn)  # each pair's braking deceleration, m/s^2
        self.brake_work = np.zeros(braking_scratch_shape(n))  # its linear program's scratch
        self.joints = np.zeros((2, n))  # the joints' acceleration bounds (rad/s^2)
        self.brake_last = np.zeros(Pn)  # the last tick's b (m/s^2; 0: none yet)
        self.last_time = -np.inf  # the last tick's time (s)
        self.pc, self.qc = _kernel_constants(s, setup.dt)
        bound = np.minimum(setup.torque_limit, OSQP_INFINITY)  # no limit: OSQP's infinity
        self.torque_bounds = np.array([-bound, bound])
        self.limits = np.array([setup.q_min, setup.q_max, setup.v_max])
        self.flat = bool(setup.robot.model.nq == n)  # position limits apply
        self.axis_w2 = setup.axis_weights * setup.axis_weights
        self.walls = terms.walls  # still walls: a compiled product (None: not all are)

    def _layout(self, asm: Assembly, n: int, Pn: int) -> None:
        """Where the kernels write in ``A.data``; the pieces they do not fill (extras).

        The kernels fill their own pieces (:class:`KernelPieces`: the assembly lists them
        first); per column of ``A``, its pair rows, its torque rows and its joint row come first
        (CSC order). Any other family or term fills itself with numpy every tick
        (:meth:`extras`), scattered into the same buffers.
        """
        width = Pn + n + 1  # per column: the pair rows, the torque rows, its joint row
        starts = asm.A.indptr[:-1]
        std = (starts[:, None] + np.arange(width)[None]).ravel()
        expected = np.concatenate([np.r_[np.arange(Pn + n), Pn + n + c] for c in range(n)])
        if not np.array_equal(asm.A.indices[std], expected):
            raise AssertionError("the single-step QP's first rows are not in the kernels' order")
        self.extra_rows = _others(asm.rows, self.kernels.rows)
        self.extra_costs = _others(asm.costs, self.kernels.costs)
        #: Every piece is the kernels' (the fast path: nothing filled by numpy).
        self.fused = not (self.extra_rows or self.extra_costs)
        if not self.extra_rows:
            self.A = asm.A.data.reshape(n, width)  # the kernels write A.data itself
            return
        self.A, self._std = np.zeros((n, width)), std  # the kernels' own, then scattered
        position = np.empty(len(asm.a_perm), dtype=np.int64)
        position[asm.a_perm] = np.arange(len(asm.a_perm))  # entry -> its place in A.data
        first = self.extra_rows[0].rows.start
        self._extra_entries = np.flatnonzero(asm.a_rows >= first)
        self._extra_positions = position[self._extra_entries]

    def extras(self, q, v, t: float, M, h, a_applied) -> None:
        """The pieces listed after the kernels' own fill themselves (numpy) and are scattered.

        They read ``state.q``, ``v``, ``t``, ``M`` (symmetric), ``h`` and ``a_applied`` (the
        last tick's acceleration).
        """
        asm = self.asm
        state = TickState(q=q, v=v, t=t, M=np.triu(M) + np.triu(M, 1).T, h=h, a_applied=a_applied)
        if self.extra_rows:
            asm.A.data[self._std] = self.A.ravel()
            for piece in self.extra_rows:
                piece.fill(state)
            asm.A.data[self._extra_positions] = asm.entries[self._extra_entries]
        if self.extra_costs:
            H, q = np.zeros((self.n, self.n)), np.zeros(self.n)
            for cost in self.extra_costs:
                cost.fill(state, H, q)
            asm.P.data += H[self.p_rows, self.p_cols]
            asm.linear += q

    def _merge(self, source: np.ndarray, target: np.ndarray, scale: np.ndarray) -> None:
        """Nearly parallel rows into the rows they are nearly like (the tighter bound)."""
        lower, state = self.asm.lower, self.state
        np.maximum.at(lower, target, lower[source] * scale)  # a target may take several
        np.maximum.at(state, target, state[source])
        lower[source], state[source] = -OSQP_INFINITY, 0

    def forget(self) -> None:
        """Forget the pairs' rows and the last tick's decelerations (a new motion)."""
        self.asm.lower[: self.n_pairs] = -OSQP_INFINITY
        self.state[:] = 0
        self.brake_last[:], self.last_time = 0.0, -np.inf

    def set_braking(self, b: float) -> None:
        """The braking row's largest deceleration ``b`` (m/s^2, > 0) from the next fill on.

        ``b`` is the most a pair is assumed able to stop with (its own is less where the
        torque limits give less: :func:`~avoidance.terms.formulas.braking_decelerations`). A
        tick that tracks a plan which brakes in time for what is ahead uses a larger one than
        a tick that tracks the reference itself (:class:`~controllers.LocalAvoidance`).
        """
        self.pc["brake_b"] = b

    def pairs(self, t: float, M: np.ndarray, h: np.ndarray) -> tuple[int, float]:
        """Every pair's terms and row bound; returns (rows on, nearest in m).

        ``M`` (upper triangle read) and ``h`` (N m) give each pair's braking deceleration;
        a tick that does not follow the last one by the period (a new motion) forgets the last
        tick's decelerations.
        """
        if not self.n_pairs:
            return 0, np.inf
        if abs(t - self.last_time - self.setup.dt) > 1e-3 * self.setup.dt:
            self.brake_last[:] = 0.0
        self.last_time = t
        merge = self.terms.compute(t)
        asm, bounds, work, fr = self.asm, self.torque_bounds, self.brake_work, self.frames
        kernels.joint_bounds(fr.q, fr.v, self.qc, self.limits, self.flat, self.joints)
        on, nearest = kernels.pair_bounds(
            self.d,
            self.dd,
            self.ddd,
            self.gJ,
            M,
            h,
            bounds,
            self.joints,
            work,
            self.brake,
            self.brake_last,
            self.pc,
            asm.lower,
            asm.upper,
            self.state,
        )
        if merge is not None and len(merge[0]):
            self._merge(*merge)
            on = int(np.count_nonzero(self.state))
        return on, nearest

    def qp(self, q, v, M, h, task: TickTask, nearest: float, posture_error: np.ndarray) -> float:
        """The QP's data in place; returns the task error (m, or rad for a joint task).

        ``task``: a :class:`~.tick_tasks.ToolTask`, :class:`~.tick_tasks.JointTask` or
        :class:`~.tick_tasks.PlanAcceleration` (its error 0: the plan's law is in it).
        """
        fr, asm, setup = self.frames, self.asm, self.setup
        Px, qvec = asm.P.data, asm.linear
        if isinstance(task, PlanAcceleration):
            kernels.joint_task_cost(task.a, self.Px_joint, Px, qvec)
            task_error = 0.0
        elif isinstance(task, JointTask):
            error = pin.difference(setup.robot.model, q, task.q)
            a_star = task.a + setup.joint_kv * (task.v - v) + setup.joint_kp * error
            kernels.joint_task_cost(a_star, self.Px_joint, Px, qvec)
            task_error = float(np.sqrt(error @ error))
        else:
            task_error = kernels.task_cost(
                fr.Jp,
                fr.B,
                fr.P,
                v,
                task.x,
                task.xd,
                task.xdd,
                setup.kp,
                setup.kv,
                self.axis_w2,
                self.p_rows,
                self.p_cols,
                self.p_reg,
                Px,
                qvec,
            )
        kernels.null_space_cost(v, self.d, self.gJ, nearest, posture_error, self.qc, qvec)
        kernels.row_data(
            M,
            h,
            v,
            q,
            self.gJ,
            self.qc,
            self.limits,
            self.torque_bounds,
            self.flat,
            self.joints,
            asm.lower,
            asm.upper,
            self.A,
        )
        return task_error

    def finish(self, M, a, h, y, tau) -> int:
        """``tau = M a + h`` within the limits, the binding pair rows marked; their count."""
        return kernels.finish(
            M, a, h, y, self.n_pairs, self.qc, self.torque_bounds, self.state, tau
        )
