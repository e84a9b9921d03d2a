r"""The single-step (reactive) avoidance QP: the fast form, for loops at 1 kHz and more.

:class:`ReactiveAvoidance` solves, every control tick, one small QP on the joint accelerations
``a`` (nv variables) with one persistent OSQP workspace, and returns ``tau = M a + h`` (equal to
Pinocchio's RNEA at ``(q, v, a)``; tested). It is the form pink and mink have (one step, no
look-ahead), on the acceleration level, with hard rows:

.. math::

    \min_a\; \tfrac12 \lVert S (J a + \dot J v - \ddot x^*) \rVert^2
          + \tfrac{w_n}{2} \lVert a - a_n \rVert^2 + \tfrac{\varepsilon}{2} \lVert a \rVert^2

- the task: the Cartesian PD acceleration ``x_dd* = x_dd_ref + Kv (x_d_ref - x_d) + Kp (x_ref - x)``
  on the task axes ``S`` (or a joint PD law when a joint reference is given);
- the null-space term ``a_n = k_g grad_q H - k_d v (+ k_p (q_posture - q))``: gradient
  projection on the clearance criterion ``H`` (:func:`~controllers.local_avoidance.
  clearance_criterion`), with a weight ``w_n`` far below the task's so that it acts in the
  task's null space (and an optional posture pull, the "posture task" of pink and mink);
- one row per (point, obstacle) pair, switched on when the pair is near or closing in within
  the braking time: ``g J a >= max(b_cbf, b_next)`` with the second-order barrier
  ``d_dd + (a0 + a1) d_d + a0 a1 (d - d_s) >= 0`` and the next-tick Taylor distance
  ``d + d_d dt + d_dd dt^2 / 2 >= d_s`` (the same row vector, so one row with the larger bound);
- torque limits ``-tau_max - h <= M a <= tau_max - h``;
- joints: one row each with the tighter of the position barrier and the velocity limit.

The tick is written for speed: frame ids resolved once (points with offsets become frames of a
private copy of the model), one Pinocchio pass for every point's Jacobian and acceleration (the
world joint Jacobian and its time derivative, :mod:`controllers.reactive_kernels`), the rest of
the arithmetic in five compiled calls on preallocated buffers, fixed sparsity (dense upper P,
dense A), OSQP's C solver driven directly (``update_data_vec`` / ``update_data_mat``, warm start
from the previous tick). Should the QP fail or miss a hard row, the fallback runs in the same tick:
``"relaxed"`` (the distance rows softened by slack variables with a large weight, the rows in
conflict reported) and then ``"brake"`` (damped gravity compensation within the torque limits).

For a look-ahead that brakes in time for what comes (and tracks far better near walls), use
:class:`~controllers.local_avoidance.LocalAvoidance`; this class trades that for a tick of tens of
microseconds (``benchmarks/tick.py``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import osqp
import pinocchio as pin
from scipy import sparse

from avoidance.geometry import Obstacle, Point, Wall, tool_point
from avoidance.interrupts import raise_if_interrupted
from avoidance.paths import Path
from controllers.local_avoidance import common_arguments
from robots.errors import InvalidParameter, SolverFailure
from robots.robot import Robot
from robots.validate import as_scalar, as_vector

__all__ = ["REACTIVE_FALLBACKS", "ReactiveAvoidance", "ReactiveSettings"]

#: The fallback levels, in the order they are tried; ``diagnostics["status"]`` is the index.
REACTIVE_FALLBACKS = ("qp", "relaxed", "brake")

_INF = 1e30  # OSQP's infinity
_SOLVED = 1  # OSQP_SOLVED
_CHECKED = (2, 7, 8)  # inaccurate, iteration or time limit: accepted if the rows hold


@dataclass(frozen=True)
class ReactiveSettings:
    """Tuning of :class:`ReactiveAvoidance`.

    Attributes:
        nullspace_weight: Weight of the null-space term against the task's 1 (dimensionless).
        nullspace_gain: ``k_g``, gain on the clearance gradient (1/s^2 per unit of ``H``).
        nullspace_damping: ``k_d`` (1/s).
        posture_gain: ``k_p`` of the posture pull (1/s^2); 0: none. The posture is the first
            configuration the controller sees unless ``posture=`` is given.
        influence_distance: ``d_inf`` of the clearance criterion (m).
        regularization: ``epsilon`` (dimensionless).
        barrier_gains: ``(a0, a1)`` of the second-order distance barrier (1/s).
        joint_barrier_gains: The same for the joint position limits (1/s).
        safety_distance: ``d_s`` (m): the rows keep every pair at least this far.
        activation_distance: A pair's row is on when it is nearer than this (m) ...
        braking_time: ... or would be within this time (s) at its approach speed, plus its
            stopping distance at ``braking_deceleration``.
        braking_deceleration: ``b`` (m/s^2): a pair approaches no faster than it can stop at
            this deceleration (``d_dot >= -sqrt(2 b (d - d_s))``, held as a barrier of gain
            ``braking_gain``); keep it below what the torque limits allow.
        braking_gain: ``k`` (1/s) of that barrier.
        brake_gain: Damping of the last fallback (1/s).
        slack_weight: Weight of the relaxed fallback's distance slacks (per (m/s^2)^2); its joint
            slacks weigh 1000 times more: the distance rows give way first.
        eps: OSQP's absolute and relative tolerances.
        max_iter: OSQP's iteration cap.
        rho: OSQP's initial step.
        check_termination: OSQP checks convergence every this many iterations.
        check_tolerance: A solution that misses a hard row by more than this (in the row's
            units, m/s^2 or N m: 1e-3 m/s^2 moves a point 5e-10 m in a 1 ms tick) counts as
            failed.
    """

    nullspace_weight: float = 1e-4
    nullspace_gain: float = 20.0
    nullspace_damping: float = 10.0
    posture_gain: float = 0.0
    influence_distance: float = 0.1
    regularization: float = 1e-8
    barrier_gains: tuple[float, float] = (400.0, 400.0)
    joint_barrier_gains: tuple[float, float] = (40.0, 40.0)
    safety_distance: float = 0.0
    activation_distance: float = 0.15
    braking_time: float = 0.1
    braking_deceleration: float = 5.0
    braking_gain: float = 50.0
    brake_gain: float = 20.0
    slack_weight: float = 1e6
    eps: float = 1e-6
    max_iter: int = 400
    rho: float = 0.1
    check_termination: int = 25
    check_tolerance: float = 1e-3

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("barrier_gains", "joint_barrier_gains"):
                if (
                    isinstance(value, (str, bytes))
                    or np.shape(value) != (2,)
                    or not all(np.isfinite(value))
                    or min(value) <= 0
                ):
                    raise InvalidParameter(f.name, value, "two positive gains (1/s)")
                object.__setattr__(self, f.name, (float(value[0]), float(value[1])))
            elif f.name in ("max_iter", "check_termination"):
                if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                    raise InvalidParameter(f.name, value, "an integer >= 1")
            elif f.name in (
                "posture_gain",
                "safety_distance",
                "nullspace_gain",
                "nullspace_damping",
            ):
                object.__setattr__(self, f.name, as_scalar(f.name, value, low=0.0))
            else:
                object.__setattr__(self, f.name, as_scalar(f.name, value, low=0.0, low_open=True))


class ReactiveAvoidance:
    """Single-step acceleration-level avoidance QP on OSQP (see the module docstring).

    Args:
        robot: The arm.
        obstacles: Walls and spheres (any :class:`~avoidance.geometry.Obstacle`).
        points: Robot points kept clear (default: the tool point).
        kp: Cartesian position gain (1/s^2), scalar or per axis (3,).
        kv: Velocity gain (1/s); default ``2 sqrt(kp)``.
        dt: Control period (s): the next-tick row and the velocity limits use it.
        reference: A tool path (``reference.sample(t)``), used when ``torque`` is called
            without ``x_ref`` (and by ``__call__``).
        task_axes: World axes of the tool tracked (default all three).
        torque_limit: Torque limits (N m), scalar or (nv,); default the model's effort limits.
        joint_kp, joint_kv: Gains of a joint reference (``q_ref``), default the task's mean.
        posture: Configuration of the posture pull (default the first q seen).
        settings: :class:`ReactiveSettings`.
        strict: Raise :class:`~robots.errors.SolverFailure` instead of falling back.

    Attributes:
        diagnostics: The last tick: ``status`` (index into :data:`REACTIVE_FALLBACKS`),
            ``fallback``, ``osqp_status``, ``iterations``, ``solve_time`` (OSQP's own, s),
            ``tick_time`` (the whole call, s), ``rows_on``, ``rows_binding``, ``pair_state``
            (per (point, obstacle) pair, point-major: 0 free, 1 row on, 2 binding),
            ``min_distance`` (m), ``violation``, ``conflicts``, ``task_error`` (m).
        acceleration: The joint acceleration (rad/s^2) of the last torque, (nv,).
        phase_times: Wall time (s) of the last tick's phases, in :attr:`PHASES` order.
        failures: Ticks per fallback level.
    """

    #: The phases timed in :attr:`phase_times`.
    PHASES = ("kinematics", "distances", "qp_build", "osqp_update", "osqp_solve", "torque")

    def __init__(
        self,
        robot: Robot,
        *,
        obstacles: Sequence[Obstacle],
        points: Sequence[Point] | None = None,
        kp: Any,
        kv: Any = None,
        dt: float = 1e-3,
        reference: Path | None = None,
        task_axes: Sequence[int] | None = None,
        torque_limit: Any = None,
        joint_kp: Any = None,
        joint_kv: Any = None,
        posture: Any = None,
        settings: ReactiveSettings | None = None,
        strict: bool = False,
    ) -> None:
        common_arguments(
            self,
            robot,
            settings if settings is not None else ReactiveSettings(),
            ReactiveSettings,
            obstacles=obstacles,
            points=points,
            kp=kp,
            kv=kv,
            dt=dt,
            reference=reference,
            task_axes=task_axes,
            torque_limit=torque_limit,
            joint_kp=joint_kp,
            joint_kv=joint_kv,
            strict=strict,
        )
        self.posture = None if posture is None else robot.check_configuration(posture, "posture")
        self._posture_given = self.posture
        self._frames()
        self._layout()
        self.failures = dict.fromkeys(REACTIVE_FALLBACKS, 0)
        self.diagnostics: dict[str, Any] = {}
        self.phase_times = np.zeros(len(self.PHASES))
        self.acceleration = np.zeros(self.n)
        self.ticks = 0

    def __repr__(self) -> str:
        return (
            f"ReactiveAvoidance({self.robot.name!r}, obstacles={len(self.obstacles)}, "
            f"points={[p.label for p in self.points]}, kp={self.kp.tolist()})"
        )

    # ------------------------------------------------------------------ construction
    def _frames(self) -> None:
        """Every point as a frame of a private model copy: one Jacobian call per point."""
        robot = self.robot
        model = pin.Model(robot.model)
        ids: dict[tuple, int] = {}

        def frame_of(p: Point) -> int:
            key = (p.frame, p.offset)
            if key not in ids:
                parent = model.getFrameId(p.frame)
                if not any(p.offset):
                    ids[key] = parent
                else:
                    f = model.frames[parent]
                    placement = f.placement * pin.SE3(np.eye(3), np.array(p.offset))
                    frame = pin.Frame(
                        f"armguard_point_{len(ids)}",
                        f.parentJoint,
                        placement,
                        pin.FrameType.OP_FRAME,
                    )
                    ids[key] = model.addFrame(frame)
            return ids[key]

        for p in self.points:
            robot.frame_id(p.frame)  # UnknownFrame, named, for a bad frame
        tool = frame_of(tool_point(robot))
        point_frames = [frame_of(p) for p in self.points]
        self.model, self.data = model, model.createData()
        self._frame_ids = list(dict.fromkeys([tool, *point_frames]))  # unique, tool first
        self._point_frames = np.array(
            [self._frame_ids.index(f) for f in point_frames], dtype=np.int64
        )
        self._radii = np.array([p.radius for p in self.points], dtype=float)
        k, n = len(self._frame_ids), self.n
        # support[k, c]: joint column c moves frame k (its parent joint's supporting chain)
        self._support = np.zeros((k, n), dtype=np.uint8)
        for row, fid in enumerate(self._frame_ids):
            for j in model.supports[model.frames[fid].parentJoint].tolist()[1:]:
                joint = model.joints[j]
                self._support[row, joint.idx_v : joint.idx_v + joint.nv] = 1
        self._P = np.zeros((k, 3))  # positions (m)
        self._Pd = np.zeros((k, 3))  # velocities (m/s)
        self._Jp = np.zeros((k, 3, n))  # LOCAL_WORLD_ALIGNED linear Jacobians
        self._B = np.zeros((k, 3))  # classical accelerations at a = 0 (m/s^2)

    def _layout(self) -> None:
        n, s = self.n, self.s
        m, o = len(self.points), len(self.obstacles)
        self.n_pairs = Pn = m * o
        self.n_rows = Pn + 2 * n
        # P: the dense upper triangle, column by column (CSC order)
        iu, ju = np.triu_indices(n)
        order = np.lexsort((iu, ju))
        self._iu, self._ju = iu[order], ju[order]
        P0 = sparse.csc_matrix((np.ones(len(self._iu)), (self._iu, self._ju)), shape=(n, n))
        # A: per column j, the Pn pair rows, the n torque rows, then joint row j (dense blocks)
        self._Acols = np.zeros((n, Pn + n + 1))
        self._Ax = self._Acols.reshape(-1)  # OSQP's A_x: the same memory
        self._Acols[:, -1] = 1.0
        rows = np.concatenate([np.arange(Pn + n), [0]])
        A_i = np.concatenate([np.r_[rows[:-1], Pn + n + j] for j in range(n)])
        A_p = np.arange(n + 1) * (Pn + n + 1)
        A0 = sparse.csc_matrix((np.ones(len(A_i)), A_i, A_p), shape=(self.n_rows, n))
        self._lu = np.array([np.full(self.n_rows, -_INF), np.full(self.n_rows, _INF)])
        self._l, self._u = self._lu[0], self._lu[1]  # OSQP's l and u, rows of one array
        self._solver = osqp.OSQP()
        self._solver.setup(
            P0,
            np.zeros(n),
            A0,
            self._l,
            self._u,
            verbose=False,
            eps_abs=s.eps,
            eps_rel=s.eps,
            max_iter=s.max_iter,
            rho=s.rho,
            polishing=False,
            warm_starting=True,
            adaptive_rho_interval=25,
            check_termination=s.check_termination,
        )
        self._ext = self._solver._solver
        # the relaxed fallback: (a, s_pair, s_joint): pair rows g J a + s_pair >= b with
        # s_pair >= 0, joint rows a + s_joint within theirs; only the torque rows stay hard,
        # so it is always feasible (M is invertible)
        nz = n + Pn + n
        iu2, ju2 = np.triu_indices(nz)
        keep = (ju2 < n) | (iu2 == ju2)
        iu2, ju2 = iu2[keep], ju2[keep]
        order2 = np.lexsort((iu2, ju2))
        self._iu2, self._ju2 = iu2[order2], ju2[order2]
        P1 = sparse.csc_matrix((np.ones(len(self._iu2)), (self._iu2, self._ju2)), shape=(nz, nz))
        A0c = A0.tocoo()
        r_pair, r_joint = np.arange(Pn), Pn + n + np.arange(n)
        rows1 = np.concatenate([A0c.row, r_pair, r_joint, self.n_rows + np.arange(Pn)])
        cols1 = np.concatenate(
            [A0c.col, n + np.arange(Pn), n + Pn + np.arange(n), n + np.arange(Pn)]
        )
        A1 = sparse.csc_matrix((np.ones(len(rows1)), (rows1, cols1)), shape=(self.n_rows + Pn, nz))
        A1.sort_indices()
        self._A1_dense = A1.toarray()
        self._A1_rows = A1.indices.copy()
        self._A1_cols = np.repeat(np.arange(A1.shape[1]), np.diff(A1.indptr))
        self._relaxed = osqp.OSQP()
        self._relaxed.setup(
            P1,
            np.zeros(nz),
            A1,
            np.full(A1.shape[0], -_INF),
            np.full(A1.shape[0], _INF),
            verbose=False,
            eps_abs=s.eps,
            eps_rel=s.eps,
            max_iter=4 * s.max_iter,
            rho=s.rho,
            polishing=True,
            eps_prim_inf=1e-12,
            eps_dual_inf=1e-12,
        )  # feasible by construction
        from controllers import reactive_kernels as kernels  # numba: imported when first used

        self._kernels = kernels
        self._state = np.zeros(Pn, dtype=np.int8)
        self._zero, self._zero3 = np.zeros(n), np.zeros(3)
        # the pairs' terms: distance Jacobian rows, distances, rates, acceleration terms
        self._gJ, self._d, self._dd, self._ddd = np.zeros((Pn, n)), *np.zeros((3, Pn))
        a0, a1 = s.barrier_gains
        pc = np.zeros(kernels.PAIR_CONSTANTS)
        # barrier: d_dd >= -(c0 gap + c1 d_dot); next tick: d_dd >= -k2 (gap + dt d_dot)
        pc[[kernels.C0, kernels.C1, kernels.K2, kernels.DT, kernels.DS]] = (
            a0 * a1,
            a0 + a1,
            2.0 / (self.dt * self.dt),
            self.dt,
            s.safety_distance,
        )
        pc[
            [
                kernels.BRAKE_B,
                kernels.BRAKE_K,
                kernels.BRAKE_T,
                kernels.ACTIVATION,
                kernels.HALF_INV_B,
            ]
        ] = (
            s.braking_deceleration,
            s.braking_gain,
            s.braking_time,
            s.activation_distance,
            0.5 / s.braking_deceleration,
        )
        self._pc = pc
        bound = np.minimum(self.torque_limit, _INF)  # no limit: OSQP's infinity
        self._torque_rows = np.array([-bound, bound])  # (lower, upper) of the torque rows
        self._dual_floor = 1e-9  # multipliers below this are round-off, not a binding row
        diag = s.nullspace_weight + s.regularization
        # a_n = k_g grad H - k_d v + k_p (q_posture - q) enters the cost as -w a_n: its scales;
        # a joint row: j0 q_min - (j1 v + j0 q) and (-v_max - v) / dt <= a
        #               <= j0 q_max - (j1 v + j0 q) and (v_max - v) / dt
        w = s.nullspace_weight
        b0, b1 = s.joint_barrier_gains
        j0, j1 = b0 * b1, b0 + b1
        fc = np.zeros(kernels.QP_CONSTANTS)
        fc[[kernels.W_DAMP, kernels.W_GRAD, kernels.W_POSTURE, kernels.INFLUENCE]] = (
            w * s.nullspace_damping,
            w * s.nullspace_gain / s.influence_distance**2,
            w * s.posture_gain,
            s.influence_distance,
        )
        fc[[kernels.J0, kernels.J1, kernels.INV_DT]] = (j0, j1, 1.0 / self.dt)
        self._fc = fc
        self._pull = bool(s.posture_gain)  # a posture pull: its error is needed
        self._axis_w2 = self._axis_w * self._axis_w
        self._p_reg = np.where(self._iu == self._ju, diag, 0.0)  # w + eps on the diagonal
        self._Px_joint = (np.eye(n) * (1.0 + diag))[self._iu, self._ju]
        self._Px = np.zeros(len(self._iu))
        self._qvec = np.zeros(n)
        self._position_limits = bool(self.model.nq == n)
        self._oMf = self.data.oMf
        self._fault: Any = None  # a test hook: called with the C solver before each solve
        # static walls: the pair terms are a few products (the common case)
        if o and all(isinstance(ob, Wall) and not ob.moving for ob in self.obstacles):
            self._walls = np.array([ob.normal for ob in self.obstacles])
            offsets = np.array([ob.offset for ob in self.obstacles])
            self._wall_offsets = offsets[None, :] + self._radii[:, None]
        else:
            self._walls = None
        with np.errstate(invalid="ignore"):
            self._joint_offsets = np.concatenate(
                [
                    np.maximum(j0 * self.q_min, -_INF),
                    np.maximum(-self.v_max / self.dt, -_INF),
                    np.minimum(j0 * self.q_max, _INF),
                    np.minimum(self.v_max / self.dt, _INF),
                ]
            )
        # every limit finite: no bound can pass OSQP's infinity, so no clamping per tick
        self._clamp = not all(
            np.all(np.isfinite(x)) for x in (self.torque_limit, self.q_min, self.q_max, self.v_max)
        )
        self._compile()

    def _compile(self) -> None:
        """Run every kernel once, so that no tick pays for numba's compilation.

        At the neutral configuration, at rest: numba compiles the kernels, or loads them from
        its cache, now. The buffers this writes are all rewritten by every tick.
        """
        q, zero, zero3 = pin.neutral(self.model), self._zero, self._zero3
        M, h = self._kinematics(q, zero)
        self._pairs(0.0)
        self._qp(q, zero, M, h, zero3, zero3, zero3, zero, zero, 0.0, False)
        self._kernels.finish(
            M,
            zero,
            h,
            np.zeros(self.n_rows),
            self.n_pairs,
            self._dual_floor,
            self._torque_rows,
            self._state,
            np.zeros(self.n),
        )
        self._l[: self.n_pairs] = -_INF
        self._state[:] = 0

    # ------------------------------------------------------------------ the tick
    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The policy form ``tau = f(t, q, v)`` for :func:`~controllers.simulation.simulate`."""
        return self.torque(q, v, t=t)

    def reset(self) -> None:
        """Forget the warm start and the posture seen (a new motion)."""
        self._ext.warm_start(self._zero, np.zeros(self.n_rows))
        self.posture = self._posture_given
        self.ticks = 0

    def torque(
        self,
        q: Any,
        v: Any,
        x_ref: Any = None,
        xd_ref: Any = None,
        xdd_ref: Any = None,
        *,
        t: float = 0.0,
        q_ref: Any = None,
        v_ref: Any = None,
        a_ref: Any = None,
        check: bool = True,
    ) -> np.ndarray:
        """Joint torques (N m), shape (nv,), for the state ``(q, v)`` at time ``t`` (s).

        Args:
            q: Configuration (rad), (nq,).
            v: Joint velocity (rad/s), (nv,).
            x_ref: Tool position reference (m), (3,); default ``reference.sample(t)``.
            xd_ref: Its velocity (m/s), (3,); default 0.
            xdd_ref: Its acceleration (m/s^2), (3,); default 0.
            t: Time (s), for the reference and moving obstacles.
            q_ref: A joint reference instead of the tool's (rad), (nq,).
            v_ref: Its velocity (rad/s), (nv,); default 0.
            a_ref: Its acceleration (rad/s^2), (nv,); default 0.
            check: Validate the inputs (a loop with its own clean arrays may pass False).

        Raises:
            InvalidParameter: bad input, or no reference at all.
            SolverFailure: in ``strict`` mode, when the QP fails.
        """
        started = time.perf_counter()
        r, s, n = self.robot, self.s, self.n
        if check:
            q, v = r.check_configuration(q), r.check_velocity(v)
            t = as_scalar("t", t)
        joint = q_ref is not None
        if joint:
            q_ref = r.check_configuration(q_ref, "q_ref")
            v_ref = self._zero if v_ref is None else r.check_velocity(v_ref, "v_ref")
            a_ref = self._zero if a_ref is None else r.check_velocity(a_ref, "a_ref")
        elif x_ref is None:
            if self.reference is None:
                raise InvalidParameter("x_ref", None, "a (3,) tool reference, or reference=")
            x_ref, xd_ref, xdd_ref = self.reference.sample(t)
        elif check:
            x_ref = as_vector("x_ref", x_ref, 3)
            xd_ref = self._zero3 if xd_ref is None else as_vector("xd_ref", xd_ref, 3)
            xdd_ref = self._zero3 if xdd_ref is None else as_vector("xdd_ref", xdd_ref, 3)
        else:
            xd_ref = self._zero3 if xd_ref is None else xd_ref
            xdd_ref = self._zero3 if xdd_ref is None else xdd_ref
        if self.posture is None:
            self.posture = np.array(q, dtype=float)
        # 1. kinematics and dynamics: one Pinocchio pass, every point's terms from it
        M, h = self._kinematics(q, v)
        t1 = time.perf_counter()
        # 2. distances and the pair rows' bounds
        rows_on, min_distance = self._pairs(t)
        t2 = time.perf_counter()
        # 3. the QP's data: cost, torque and joint rows, the constraint matrix
        model = self.model
        posture_error = pin.difference(model, q, self.posture) if self._pull else self._zero
        if joint:
            error = pin.difference(model, q, q_ref)
            a_star = a_ref + self.joint_kv * (v_ref - v) + self.joint_kp * error
            self._qp(
                q,
                v,
                M,
                h,
                self._zero3,
                self._zero3,
                self._zero3,
                posture_error,
                a_star,
                min_distance,
                joint,
            )
            task_error = math.hypot(*error.tolist())
        else:
            task_error = self._qp(
                q, v, M, h, x_ref, xd_ref, xdd_ref, posture_error, self._zero, min_distance, joint
            )
        Pn, state = self.n_pairs, self._state
        qvec, Px = self._qvec, self._Px
        t3 = time.perf_counter()
        # 4. OSQP: the C solver directly; it warm starts from its previous solution itself
        ext = self._ext
        ext.update_data_vec(qvec, self._l, self._u)  # positional: keywords parse slowly
        ext.update_data_mat(Px, None, self._Ax, None)  # (P_x, P_i, A_x, A_i)
        t4 = time.perf_counter()
        failed: str | None = None
        try:
            if self._fault is not None:
                self._fault(ext)
            ext.solve()
            info = ext.info
            status, iters, solve_time = info.status_val, info.iter, info.solve_time
            raise_if_interrupted(status)  # Ctrl-C during the solve: OSQP caught it
            solution = ext.solution
            a = solution.x  # the binding returns a fresh array
        except Exception as exc:  # any solver fault falls back, and is reported
            status, iters, solve_time, a = -1, 0, 0.0, None
            failed = f"solver raised {type(exc).__name__}: {exc}"
        t5 = time.perf_counter()
        # 5. accept, or fall back in the same tick. "solved" bounds the rows' violation by
        # OSQP's tolerance (eps_abs + eps_rel |Ax|, unscaled); anything else is checked here
        if status == _SOLVED:
            ok, violation = True, info.prim_res
        elif a is not None and status in _CHECKED:
            violation = self._violation(a)
            ok = violation <= s.check_tolerance
        else:
            ok = False
        if ok:
            tau = np.empty(n)
            rows_binding = self._kernels.finish(
                M, a, h, solution.y, Pn, self._dual_floor, self._torque_rows, state, tau
            )
            info_out: dict[str, Any] = {
                "status": 0,
                "fallback": "qp",
                "osqp_status": _STATUS.get(status, "solved"),
                "iterations": iters,
                "solve_time": solve_time,
                "violation": violation,
                "rows_binding": rows_binding,
                "inaccurate": int(status != _SOLVED),
                "conflicts": [],
            }
            self.acceleration = a
        else:
            violation = self._violation(a) if a is not None else np.inf
            why = failed or (
                f"{_status_name(status)}, rows missed by {violation:.3g}"
                if a is not None
                else _status_name(status)
            )
            if self.strict:
                raise SolverFailure(why, iters, self._missed(a))
            ext.warm_start(self._zero, np.zeros(self.n_rows))  # no stale start after a fault
            M = np.triu(M) + np.triu(M, 1).T  # Pinocchio's CRBA: the upper triangle
            tau, info_out = self._fallback(Px, qvec, M, h, v)
            info_out["primary_status"] = why
            self.acceleration = np.linalg.solve(M, tau - h)
            low, high = self._torque_rows
            np.minimum(tau, high, out=tau)
            np.maximum(tau, low, out=tau)
        self.failures[info_out["fallback"]] += 1
        self.ticks += 1
        t6 = time.perf_counter()
        times = self.phase_times
        times[0], times[1], times[2] = t1 - started, t2 - t1, t3 - t2
        times[3], times[4], times[5] = t4 - t3, t5 - t4, t6 - t5
        info_out["rows_on"] = rows_on
        info_out["min_distance"] = min_distance
        info_out["task_error"] = task_error
        info_out["pair_state"] = state.copy()
        info_out["tick_time"] = t6 - started
        self.diagnostics = info_out
        return tau

    def _kinematics(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every frame's terms from one Pinocchio pass; returns ``(M, h)``.

        Positions, velocities, Jacobians and classical accelerations of the frames, from the
        world joint Jacobian and its time derivative; of CRBA's ``M`` only the upper triangle
        is read.
        """
        model, data, oMf, P = self.model, self.data, self._oMf, self._P
        pin.computeJointJacobiansTimeVariation(model, data, q, v)  # kinematics, J, dJ
        pin.updateFramePlacements(model, data)
        for k, fid in enumerate(self._frame_ids):
            P[k] = oMf[fid].translation
        self._kernels.frame_terms(data.J, data.dJ, v, P, self._support, self._Jp, self._B, self._Pd)
        return pin.crba(model, data, q), pin.nonLinearEffects(model, data, q, v)

    def _pairs(self, t: float) -> tuple[int, float]:
        """Every (point, obstacle) pair's terms and row bound; returns (rows on, nearest in m).

        See :func:`~controllers.reactive_kernels.pair_bounds`.
        """
        if not self.n_pairs:
            return 0, math.inf
        k = self._kernels
        d, dd, ddd, gJ = self._d, self._dd, self._ddd, self._gJ
        if self._walls is not None:  # static walls
            k.wall_pairs(
                self._Jp,
                self._B,
                self._P,
                self._Pd,
                self._point_frames,
                self._walls,
                self._wall_offsets,
                gJ,
                d,
                dd,
                ddd,
            )
        else:
            rows = self._point_frames
            m, o, n = len(rows), len(self.obstacles), self.n
            G = np.empty((m, o, 3))
            P, Pd, B = self._P[rows], self._Pd[rows], self._B[rows]
            for j, ob in enumerate(self.obstacles):
                d[j::o], G[:, j], dd[j::o], ddd[j::o] = ob.distance_terms_many(
                    P, Pd, B, t, self._radii
                )
            gJ[:] = np.matmul(G, self._Jp[rows]).reshape(m * o, n)
        return k.pair_bounds(d, dd, ddd, self._pc, self._l, self._state)

    def _qp(
        self, q, v, M, h, x_ref, xd_ref, xdd_ref, posture_error, a_star, min_distance, joint
    ) -> float:
        """The QP's data in place; returns the task error (m).

        See :func:`~controllers.reactive_kernels.qp_data`.
        """
        return self._kernels.qp_data(
            self._Jp,
            self._B,
            self._P,
            M,
            h,
            v,
            q,
            x_ref,
            xd_ref,
            xdd_ref,
            self.kp,
            self.kv,
            self._axis_w2,
            self._d,
            self._gJ,
            min_distance,
            posture_error,
            a_star,
            self._fc,
            joint,
            self._position_limits,
            self._clamp,
            self._lu,
            self._qvec,
            self._Px,
            self._Acols,
            self._iu,
            self._ju,
            self._p_reg,
            self._Px_joint,
            self._joint_offsets,
            self._torque_rows,
        )

    # ------------------------------------------------------------------ checks and fallbacks
    def _residuals(self, a: np.ndarray) -> np.ndarray:
        """How far each row of this tick's QP misses its bounds at ``a`` (<= 0: it holds).

        The rows are those in ``_Acols`` (filled before the solve): column ``j`` of the pair
        and torque rows is ``_Acols[j, :-1]``; the joint rows are the identity.
        """
        Ax = np.concatenate((a @ self._Acols[:, :-1], a))
        return np.maximum(self._l - Ax, Ax - self._u)

    def _violation(self, a: np.ndarray) -> float:
        """The worst row miss at ``a`` (0 if all hold; inf for a non-finite ``a``)."""
        if not np.all(np.isfinite(a)):
            return np.inf
        return float(max(self._residuals(a).max(), 0.0))

    def _missed(self, a: np.ndarray | None) -> list[str]:
        if a is None or not np.all(np.isfinite(a)):
            return []
        bad = np.flatnonzero(self._residuals(a) > self.s.check_tolerance)
        return [self.row_name(int(i)) for i in bad]

    def row_name(self, row: int) -> str:
        """A readable name of QP row ``row`` (e.g. ``"distance: tool / wall x = 0.3 m"``)."""
        Pn, n = self.n_pairs, self.n
        if row < Pn:
            i, j = divmod(row, len(self.obstacles))
            return f"distance: {self.points[i].label} / {self.obstacles[j].name}"
        if row < Pn + n:
            return f"torque: {self.robot.joint_names[row - Pn]}"
        return f"joint limits: {self.robot.joint_names[row - Pn - n]}"

    def _fallback(self, Px, qvec, M, h, v) -> tuple[np.ndarray, dict[str, Any]]:
        s, n, Pn = self.s, self.n, self.n_pairs
        nz = n + Pn + n
        P = np.zeros((nz, nz))
        P[self._iu, self._ju] = Px
        P[np.arange(n, n + Pn), np.arange(n, n + Pn)] = s.slack_weight
        P[np.arange(n + Pn, nz), np.arange(n + Pn, nz)] = 1e3 * s.slack_weight  # joints last
        Px2 = P[self._iu2, self._ju2]
        dense = self._A1_dense
        dense[: Pn + n, :n] = self._Acols[:, :-1].T  # this tick's pair and torque rows
        Ax2 = dense[self._A1_rows, self._A1_cols]  # CSC data order
        on = self._state > 0  # the pairs whose rows are on (no binding marks yet)
        l2 = np.concatenate([self._l, np.where(on, 0.0, -_INF)]) if Pn else self._l.copy()
        u2 = np.concatenate([self._u, np.full(Pn, _INF)]) if Pn else self._u.copy()
        q2 = np.concatenate([qvec, np.zeros(Pn + n)])
        try:
            self._relaxed.update(q=q2, l=l2, u=u2, Px=Px2, Ax=Ax2)
            res = self._relaxed.solve(raise_error=False)
            raise_if_interrupted(res.info.status_val)
            # best effort: any finite answer (its torque is clipped to the limits below)
            ok = res.info.status_val in (_SOLVED, *_CHECKED) and np.all(np.isfinite(res.x))
        except Exception:  # the brake below
            ok, res = False, None
        if ok:
            a, slack = res.x[:n], np.abs(res.x[n:])
            # the rows that gave way (above the solver's accuracy at this slack's scale)
            used = np.flatnonzero(slack > max(s.check_tolerance, 1e-3 * slack.max()))
            used = np.where(used < Pn, used, used + n)  # joint slacks: rows after the torque
            return M @ a + h, {
                "status": 1,
                "fallback": "relaxed",
                "osqp_status": res.info.status,
                "iterations": res.info.iter,
                "solve_time": res.info.solve_time,
                "violation": float(slack.max()),
                "rows_binding": 0,
                "inaccurate": 1,
                "conflicts": [self.row_name(int(r)) for r in used],
            }
        tau = h - M @ (s.brake_gain * v)
        return tau, {
            "status": 2,
            "fallback": "brake",
            "osqp_status": "failed",
            "iterations": 0,
            "solve_time": 0.0,
            "violation": np.inf,
            "rows_binding": 0,
            "inaccurate": 1,
            "conflicts": [],
        }


_STATUS = {
    1: "solved",
    2: "solved inaccurate",
    3: "primal infeasible",
    4: "primal infeasible inaccurate",
    5: "dual infeasible",
    6: "dual infeasible inaccurate",
    7: "maximum iterations reached",
    8: "run time limit reached",
    9: "problem non convex",
    10: "interrupted by user",
    11: "unsolved",
    -1: "solver error",
}


def _status_name(value: int) -> str:
    return _STATUS.get(int(value), f"status {value}")
