r"""Local (on-line) avoidance: one OSQP solve per control tick, then computed torque by RNEA.

Every tick :class:`LocalAvoidance` solves one sparse QP over a short horizon of joint
accelerations, applies the first one through ``tau = RNEA(q, v, a_0)`` and starts again at the
next tick from the measured state (receding horizon). With ``horizon=1`` it is the classic
reactive acceleration QP; with a longer horizon it looks ahead along the known reference and
starts to leave a path that runs into a wall before it gets there, which a reactive law cannot.

Variables, for knots :math:`k = 1..N` at times :math:`\tau_1 = dt` (the next tick) and
:math:`\tau_k = dt + (k - 1) h`: the accelerations :math:`a_0 .. a_{N-1}` (held over each
interval), the joint displacements :math:`\delta_k` from the measured configuration and the
velocities :math:`v_k`, tied by the exact double-integrator rows
:math:`\delta_{k+1} = \delta_k + h_k v_k + h_k^2 a_k / 2`, :math:`v_{k+1} = v_k + h_k a_k`.

Cost (every term is a weighted least-squares term; weights in :class:`LocalSettings`):

- **task**: the tool acceleration tracking the Cartesian PD law,
  :math:`\ddot x^* = \ddot x_{ref} + K_v(\dot x_{ref} - \dot x) + K_p(x_{ref} - x)`, as
  :math:`\|J a_0 + \dot J \dot q - \ddot x^*\|^2`; and at every knot the tool position
  (linearised about the previous solution) and velocity tracking the reference at the knot's
  time, moved out of the obstacles (for one wall the thesis's clipped path). With
  ``horizon=1`` the knot tracks the motion under the PD command instead, and the QP is the
  classic reactive law; with a longer horizon the knots see the wall and the corners coming,
  and the tool leaves a path that runs into a wall before it gets there, which no reactive law
  can do. A reference farther than ``max_task_error`` is dragged to that distance;
- **gradient projection**, :math:`\|N_k (a_k - (k_H \nabla H - k_d v_k))\|^2` at every stage,
  :math:`N = I - J^+ J` from the damped pseudo-inverse of the task Jacobian, and :math:`H` the
  clearance criterion :func:`clearance_criterion`; it vanishes where the task takes every degree
  of freedom and moves the arm in its self-motion where there is redundancy;
- a small regularisation of the accelerations.

Hard rows (a fixed number of rows: a row that is not needed keeps an infinite bound, so the
sparsity never changes and OSQP is set up once):

- **wall distance** of every (point, obstacle) pair: the second-order barrier
  :math:`\ddot d + (\alpha_0 + \alpha_1)\dot d + \alpha_0\alpha_1 (d - d_s) \ge 0` on
  :math:`a_0` (the obstacle's own velocity and acceleration in :math:`\dot d, \ddot d`), and
  the distance at the next tick (second-order Taylor expansion), the linearised distance
  :math:`d(q_k) \ge d_s` at every knot, and a terminal row at the last knot,
  :math:`d_N + (T_b/2)\,\dot d_N \ge d_s`, so that the horizon ends in a state that can still
  brake;
- **torque limits** :math:`\tau_{min} \le \tau_k \le \tau_{max}` at every stage: exact,
  :math:`M(q) a_0 + h(q, v)`, on the first; the RNEA linearised in
  :math:`(a_k, v_k, \delta_k)` about the plan (Pinocchio's RNEA derivatives) on the others, so
  the plan knows what braking at speed costs (Coriolis and centrifugal torques included);
- **joint limits**: positions by the same second-order barrier on :math:`a_0` and as bounds at
  every knot; velocities as bounds at every knot.

The linearisation point is the previous tick's solution shifted by one tick and re-integrated
from the measured state (a real-time iteration); it also warm-starts OSQP.

Fallback, in this order, in the same tick, never a NaN torque:

1. ``"qp"``: the QP above, accepted when OSQP reports *solved* (or *solved inaccurate*) and the
   solution meets the hard rows acting on the applied acceleration
   (:attr:`LocalSettings.check_tolerance`);
2. ``"previous"``: the previous tick's plan shifted by one tick (it was planned to brake in
   time), if its first acceleration still meets those rows;
3. ``"relaxed"``: a one-stage QP on :math:`a_0` alone, the reactive law: the first-stage task
   term, the distance, barrier and joint-barrier rows softened by slacks of large cost, the
   torque rows hard (so it is always feasible); the rows whose slack is used are reported in
   ``diagnostics["conflicts"]``;
4. ``"brake"``: damped gravity compensation ``tau = h(q, v) - M k_b v``, clipped to the torque
   limits, when both solves fail.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import osqp
import pinocchio as pin
import scipy.linalg

from avoidance.geometry import Obstacle, Point, tool_point
from avoidance.interrupts import raise_if_interrupted
from avoidance.paths import Path
from avoidance.points import PointSet
from avoidance.qp.sparse import csc_with_map
from robots.errors import InvalidParameter, SolverFailure
from robots.robot import Robot
from robots.validate import as_scalar, as_vector

__all__ = ["FALLBACKS", "LocalAvoidance", "LocalSettings", "clearance_criterion"]

#: The fallback levels, in the order they are tried; ``diagnostics["status"]`` is the index.
FALLBACKS = ("qp", "previous", "relaxed", "brake")

_SOLVED = osqp.SolverStatus.OSQP_SOLVED
_SLACK_SCALE = 1e-4  # m: the unit of the relaxed fallback's slack variables
# statuses whose solution is checked against the rows: an inaccurate one (OSQP met its looser
# tolerances only) is used if the check of the rows acting on a_0 passes, and is flagged as such;
# anything else (maximum iterations, infeasible, non-convex, interrupted) goes to the fallback
_USABLE = (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)


def clearance_criterion(d: np.ndarray, influence: float) -> tuple[float, np.ndarray]:
    r"""The gradient-projection criterion ``H`` of distances ``d`` and its derivative.

    .. math:: H = -\tfrac12 \sum_i \left(\frac{d_i^{inf} - d_i}{d_i^{inf}}\right)^2
              \quad\text{over the pairs with } d_i < d^{inf}

    ``H`` is 0 when every pair is farther than ``influence`` (m) and decreases smoothly (C1) as a
    pair comes closer, so ascending it pushes the closest pairs away first.

    Returns:
        ``(H, dH/dd)``, the second of the shape of ``d`` (1/m).
    """
    gap = np.maximum(influence - np.asarray(d, dtype=float), 0.0) / influence
    return -0.5 * float(np.sum(gap * gap)), gap / influence


@dataclass(frozen=True)
class LocalSettings:
    """Tuning of :class:`LocalAvoidance` (defaults used for every scenario of the thesis).

    Attributes:
        horizon: Number of knots ``N`` (1: the reactive one-tick QP).
        horizon_step: Spacing ``h`` of the knots (s).
        fine_steps: The first ``fine_steps`` knot intervals are ``fine_step`` long instead
            (finer resolution where the plan is applied, coarser look-ahead after).
        fine_step: Their length (s).
        tracking_weight: Weight of the knot tool-position tracking (1/m^2, per unit horizon time).
        velocity_weight: Weight of the knot tool-velocity tracking relative to the position's
            (s^2): a velocity error of 1 m/s costs as much as a position error of
            ``sqrt(velocity_weight)`` m. It damps the plan, which otherwise would race to a far
            target at the velocity limits.
        acceleration_weight: Weight of the first-stage tool-acceleration PD term ((m/s^2)^-2).
        nullspace_weight: Weight of the gradient-projection term ((rad/s^2)^-2).
        nullspace_gain: ``k_H`` (rad/s^2 per unit of grad H, which is 1/m * m/rad).
        nullspace_damping: ``k_d`` (1/s), the self-motion damping.
        influence_distance: ``d_inf`` of :func:`clearance_criterion` (m).
        regularization: Weight of ``|a_k|^2`` ((rad/s^2)^-2).
        smoothing_weight: Weight of ``|a_0 - a_0(previous tick)|^2`` ((rad/s^2)^-2): it keeps the
            applied acceleration from chattering between ticks.
        max_task_error: The tool error the task acts on is saturated at this norm (m): a
            reference farther away (or jumping through a wall) is shifted, along the whole
            horizon, to this distance from the tool, so it pulls no harder than one this far.
        max_joint_error: The same for the joint-space task (rad).
        task_damping: Damping ``lambda`` of the task pseudo-inverse (m), for ``N``.
        barrier_gains: ``(alpha_0, alpha_1)`` of the wall barrier (1/s).
        joint_barrier_gains: The same for the joint position limits (1/s).
        safety_distance: ``d_s`` (m): the distance every point keeps from every obstacle.
        activation_distance: A (point, obstacle) row is switched on when the predicted distance is
            below this (m); farther rows keep an infinite bound.
        braking_time: ``T_b`` (s) of the terminal rows: at the end of the horizon every point
            must be able to stop before its obstacles at a constant deceleration lasting
            ``T_b``, i.e. ``d_N + (T_b / 2) d_dot_N >= d_s`` (a point racing at a wall is seen
            before the horizon reaches it).
        plan_torque_fraction: The stages after the first plan with this fraction of the torque
            limits (the first, applied, has all of it): the reserve absorbs what the linearised
            plan mispredicts, so that a planned braking can be carried out.
        brake_gain: ``k_b`` of the ``"brake"`` fallback (1/s).
        acceleration_scale: Variable scaling of the QP (rad/s^2): accelerations are solved in
            units of it, velocities of it times ``h``, displacements of it times ``h^2``.
        slack_weight: Cost of the relaxed fallback's slacks (per m^2: its soft rows are
            expressed as distances, or rad^2 for the joint barrier).
        eps_abs, eps_rel: OSQP tolerances (OSQP's defaults, 1e-3, let rows be missed by 1e-4
            and more).
        max_iter: OSQP iteration limit per solve.
        rho: OSQP's initial ADMM step.
        adaptive_rho_interval: OSQP adapts rho every this many iterations (a fixed interval, so
            runs are reproducible: OSQP's default adapts on measured time).
        polish: OSQP solution polishing.
        check_tolerance: A solution is rejected when applying its first acceleration for one
            tick would miss a distance or joint-position row by more than this (m or rad).
        torque_tolerance: ... or a torque limit by more than this fraction of ``1 + limit``;
            the torque is then clipped to the limits exactly.
    """

    horizon: int = 16
    horizon_step: float = 6e-3
    fine_steps: int = 0
    fine_step: float = 2e-3
    tracking_weight: float = 1e6
    velocity_weight: float = 3e-3
    acceleration_weight: float = 1e-4
    nullspace_weight: float = 1e-2
    nullspace_gain: float = 20.0
    nullspace_damping: float = 10.0
    influence_distance: float = 0.1
    regularization: float = 1e-5
    smoothing_weight: float = 1e-4
    max_task_error: float = 0.05
    max_joint_error: float = 3.2
    task_damping: float = 1e-3
    barrier_gains: tuple[float, float] = (400.0, 400.0)
    joint_barrier_gains: tuple[float, float] = (40.0, 40.0)
    safety_distance: float = 0.0
    activation_distance: float = 0.15
    braking_time: float = 0.1
    plan_torque_fraction: float = 0.8
    brake_gain: float = 20.0
    acceleration_scale: float = 100.0
    slack_weight: float = 1e8
    eps_abs: float = 1e-5
    eps_rel: float = 1e-5
    max_iter: int = 4000
    rho: float = 0.1
    adaptive_rho_interval: int = 100
    polish: bool = True
    check_tolerance: float = 1e-5
    torque_tolerance: float = 1e-4

    def __post_init__(self) -> None:
        if not isinstance(self.horizon, int) or isinstance(self.horizon, bool) or self.horizon < 1:
            raise InvalidParameter("horizon", self.horizon, "an integer >= 1")
        if not isinstance(self.fine_steps, int) or not 0 <= self.fine_steps <= self.horizon:
            raise InvalidParameter("fine_steps", self.fine_steps, "an integer in [0, horizon]")
        for name in ("max_iter", "adaptive_rho_interval"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise InvalidParameter(name, value, "an integer >= 1")
        positive = (
            "rho",
            "plan_torque_fraction",
            "braking_time",
            "max_task_error",
            "max_joint_error",
            "horizon_step",
            "fine_step",
            "tracking_weight",
            "influence_distance",
            "task_damping",
            "brake_gain",
            "acceleration_scale",
            "slack_weight",
            "eps_abs",
            "eps_rel",
            "check_tolerance",
            "torque_tolerance",
            "activation_distance",
        )
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("horizon", "max_iter", "polish", "fine_steps", "adaptive_rho_interval"):
                continue
            if f.name in ("barrier_gains", "joint_barrier_gains"):
                pair = as_vector(f.name, value, 2)
                if np.any(pair <= 0.0):
                    raise InvalidParameter(f.name, value, "two positive rates (1/s)")
                object.__setattr__(self, f.name, (float(pair[0]), float(pair[1])))
                continue
            checked = as_scalar(f.name, value, low=0.0, low_open=f.name in positive)
            object.__setattr__(self, f.name, checked)


class LocalAvoidance:
    """On-line avoidance: a horizon QP on the joint accelerations solved by OSQP every tick.

    Args:
        robot: The arm; its model is the controller's model.
        obstacles: Walls and spheres (:class:`~avoidance.geometry.Obstacle`), possibly moving.
        points: Robot points kept clear; None means the tool point (the thesis's choice).
        kp: Cartesian position gain (1/s^2), scalar or shape (3,).
        kv: Cartesian velocity gain (1/s), scalar or (3,); default ``2 sqrt(kp)``.
        dt: Control period (s): the time of the first knot.
        reference: The tool reference path (world, m); when given, ``torque`` needs only
            ``q, v, t`` and the knots look ahead along it.
        task_axes: World axes of the tool position the task tracks (indices into x, y, z);
            default all three. ``(1, 2)`` is the CRS arm's redundant 2-D task.
        torque_limit: Torque bound (N m), scalar or (nv,); default the model's effort limits
            (``inf`` or 0 in the model means none).
        joint_kp, joint_kv: Gains of the joint-space task (1/s^2, 1/s), used on the ticks
            given a ``q_ref``; default the Cartesian gains (scalar) or their mean.
        settings: :class:`LocalSettings`.
        strict: Raise :class:`~robots.errors.SolverFailure` instead of falling back.

    Attributes:
        diagnostics: The last tick's figures: ``status`` (index into :data:`FALLBACKS`),
            ``fallback`` (its name), ``osqp_status``, ``iterations``, ``solve_time`` (OSQP's own,
            s), ``tick_time`` (the whole call, s), ``rows_on`` (distance rows switched on),
            ``rows_binding`` (those at their bound: non-zero multiplier; 0 on a fallback tick),
            ``min_distance`` (m, now), ``violation``
            (worst hard-row violation of the accepted solution), ``conflicts`` (names of the rows
            the relaxed fallback softened), ``task_error`` (m), ``pair_state`` (one int8 per
            (point, obstacle) pair, point-major, shape (m * o,): 0 free, 1 its distance rows are
            switched on, 2 one of them is binding; what the playback colours the points by).
    """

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
        settings: LocalSettings | None = None,
        strict: bool = False,
    ) -> None:
        self.model = robot.model
        self.data = robot.model.createData()
        common_arguments(
            self,
            robot,
            settings if settings is not None else LocalSettings(),
            LocalSettings,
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
        # the tool (task point) first, then the checked points: one PointSet, frames resolved once
        self._pts = PointSet(robot, [tool_point(robot), *self.points])
        self._radii = self._pts.radii[1:].copy()
        tool = tool_point(robot)
        self._tool_radius = max(
            [p.radius for p in self.points if p.frame == tool.frame and not any(p.offset)],
            default=0.0,
        )
        self._layout()
        self._gains_in_time()
        self._setup_solvers()
        self._t_prev: float | None = None
        self._x_prev: np.ndarray | None = None
        self._a_applied: np.ndarray | None = None
        self._y: np.ndarray | None = None
        self._pair_on = np.zeros((len(self.points), len(self.obstacles)), dtype=bool)
        self.diagnostics: dict[str, Any] = {}
        self.ticks = 0
        self.failures = dict.fromkeys(FALLBACKS, 0)

    # ------------------------------------------------------------------ construction
    def __repr__(self) -> str:
        return (
            f"LocalAvoidance({self.robot.name!r}, obstacles={len(self.obstacles)}, "
            f"points={[p.label for p in self.points]}, kp={self.kp.tolist()}, "
            f"horizon={self.s.horizon})"
        )

    def _layout(self) -> None:
        """Fix the variable and row layout, the sparsity of P and A, and the constant values."""
        n, N = self.n, self.s.horizon
        self.n_pairs = len(self.points) * len(self.obstacles)
        Pn = self.n_pairs
        self.ia = [k * n for k in range(N)]  # a_k, k = 0..N-1
        self.iq = [None] + [N * n + (k - 1) * n for k in range(1, N + 1)]  # delta_k, k = 1..N
        self.iv = [None] + [2 * N * n + (k - 1) * n for k in range(1, N + 1)]  # v_k, k = 1..N
        self.nx = 3 * N * n
        # knot times and stage lengths
        h = np.full(N, self.s.horizon_step)
        h[: self.s.fine_steps] = self.s.fine_step
        self.h = h
        self.tau = np.cumsum(h)  # tau_1..tau_N
        self._starts = np.concatenate([[0.0], self.tau[:-1]])  # each stage's start time
        self.knot_weight = self.s.tracking_weight * h / self.tau[-1]
        # ---- P: upper-triangular dense blocks, in this order
        iu, ju = np.triu_indices(n)
        self._iu, self._ju = iu, ju
        prow, pcol = [], []

        def upper(r0: int, c0: int) -> None:
            prow.extend(r0 + iu)
            pcol.extend(c0 + ju)

        def full(r0: int, c0: int) -> None:
            rr, cc = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
            prow.extend(r0 + rr.ravel())
            pcol.extend(c0 + cc.ravel())

        for k in range(N):
            upper(self.ia[k], self.ia[k])
        for k in range(1, N):
            full(self.ia[k], self.iv[k])
        for k in range(1, N + 1):
            upper(self.iv[k], self.iv[k])
        for k in range(1, N + 1):
            upper(self.iq[k], self.iq[k])
        self._P_rows, self._P_cols = np.array(prow), np.array(pcol)
        # ---- A rows, in groups
        rows, cols, vals = [], [], []
        r = 0

        def entry(i: int, j: int, v: float) -> None:
            rows.append(i)
            cols.append(j)
            vals.append(v)

        groups = {}
        start = r
        for k in range(N):  # dynamics: delta_{k+1} - delta_k - h v_k - h^2/2 a_k = (k=0: h v)
            hk = h[k]
            for i in range(n):
                entry(r + i, self.iq[k + 1] + i, 1.0)
                entry(r + i, self.ia[k] + i, -0.5 * hk * hk)
                if k > 0:
                    entry(r + i, self.iq[k] + i, -1.0)
                    entry(r + i, self.iv[k] + i, -hk)
                entry(r + n + i, self.iv[k + 1] + i, 1.0)
                entry(r + n + i, self.ia[k] + i, -hk)
                if k > 0:
                    entry(r + n + i, self.iv[k] + i, -1.0)
            r += 2 * n
        groups["dynamics"] = (start, r)
        self._n_const = len(vals)
        # the entries below change every tick; their values are filled block by block
        start = r
        for k in range(1, N + 1):  # knot distance rows: one (1 x n) block per pair
            for _ in range(Pn):
                for j in range(n):
                    entry(r, self.iq[k] + j, 0.0)
                r += 1
        groups["knot_distance"] = (start, r)
        start = r
        for _ in range(Pn):  # terminal braking rows: d(q_N) + T_b/2 d_dot_N >= d_s
            for j in range(n):
                entry(r, self.iq[N] + j, 0.0)
            for j in range(n):
                entry(r, self.iv[N] + j, 0.0)
            r += 1
        groups["terminal"] = (start, r)
        start = r
        for _ in range(Pn):  # second-order barrier rows on a_0
            for j in range(n):
                entry(r, self.ia[0] + j, 0.0)
            r += 1
        groups["barrier"] = (start, r)
        start = r
        for _ in range(Pn):  # the distance at the next tick, second-order Taylor, on a_0
            for j in range(n):
                entry(r, self.ia[0] + j, 0.0)
            r += 1
        groups["next_tick"] = (start, r)
        start = r
        for k in range(N):  # torque rows: M_k a_k (+ dtau/dv v_k + dtau/dq delta_k for k >= 1)
            for i in range(n):
                for j in range(n):
                    entry(r + i, self.ia[k] + j, 0.0)
                if k > 0:
                    for j in range(n):
                        entry(r + i, self.iv[k] + j, 0.0)
                    for j in range(n):
                        entry(r + i, self.iq[k] + j, 0.0)
            r += n
        groups["torque"] = (start, r)
        self._n_var = len(vals) - self._n_const
        # constant identity rows: the joint barrier on a_0, then positions and velocities
        for name, firsts in (
            ("joint_barrier", [self.ia[0]]),
            ("joint_position", self.iq[1:]),
            ("joint_velocity", self.iv[1:]),
        ):
            start = r
            for first in firsts:
                for i in range(n):
                    entry(r + i, first + i, 1.0)
                r += n
            groups[name] = (start, r)
        self.groups = groups
        self.n_rows = r
        self._A_rows, self._A_cols = np.array(rows), np.array(cols)
        self._A_vals = np.array(vals, dtype=float)
        var_lo = self._n_const
        self._A_var = slice(var_lo, var_lo + self._n_var)
        self._soft_rows = np.concatenate(
            [np.arange(*groups[g]) for g in ("barrier", "next_tick", "joint_barrier")]
        )
        self._dyn_rhs = np.zeros(groups["dynamics"][1])
        # per-row tolerance of the solution check (inf: not checked, re-planned next tick)
        tol = np.full(r, np.inf)
        over_tick = self.s.check_tolerance * 2.0 / (self.dt * self.dt)  # m or rad -> per s^2
        for name in ("barrier", "next_tick", "joint_barrier"):
            tol[slice(*groups[name])] = over_tick
        lo = groups["torque"][0]
        self._torque0 = np.arange(lo, lo + n)
        finite = np.where(np.isfinite(self.torque_limit), self.torque_limit, 0.0)
        tol[lo : lo + n] = self.s.torque_tolerance * (1.0 + finite)
        self._tol = tol
        plan = np.tile(self.torque_limit, (N, 1))
        plan[1:] *= self.s.plan_torque_fraction  # the plan keeps a reserve for what it mispredicts
        self._stage_limits = plan

    def _gains_in_time(self) -> None:
        """The PD error decay ``[e, e_dot](tau) = Phi(tau) [e0, e_dot0]`` at every knot."""

        def decay(kp: np.ndarray, kv: np.ndarray) -> np.ndarray:
            out = np.zeros((len(self.tau), len(kp), 2, 2))
            for i, (p, d) in enumerate(zip(kp, kv, strict=True)):
                F = np.array([[0.0, 1.0], [-p, -d]])
                for k, tk in enumerate(self.tau):
                    out[k, i] = scipy.linalg.expm(F * tk)
            return out

        self._phi_task = decay(self.kp, self.kv)
        self._phi_joint = decay(self.joint_kp, self.joint_kv)

    def _setup_solvers(self) -> None:
        # variables are scaled, x = D x_hat, so that a unit of each block moves the cost alike:
        # accelerations by a_scale, velocities by a_scale h, displacements by a_scale h^2
        n, N = self.n, self.s.horizon
        a_scale, h = self.s.acceleration_scale, self.s.horizon_step
        D = np.empty(self.nx)
        D[: N * n] = a_scale
        D[N * n : 2 * N * n] = a_scale * h * h
        D[2 * N * n :] = a_scale * h
        self._D = D
        self._p_scale = D[self._P_rows] * D[self._P_cols]
        self._a_scale = D[self._A_cols]
        n_p = len(self._P_rows)
        P, self._p_perm = csc_with_map(self._P_rows, self._P_cols, np.ones(n_p), (self.nx, self.nx))
        A, self._a_perm = csc_with_map(
            self._A_rows, self._A_cols, np.ones(len(self._A_rows)), (self.n_rows, self.nx)
        )
        self._A = A
        # relaxed fallback: a_0 and one slack per soft row; the torque rows of stage 0 hard
        ns = len(self._soft_rows)
        self.n_slack = ns
        nr = n + ns
        pr, pc = np.triu_indices(n)
        r_rows = [pr, n + np.arange(ns)]
        r_cols = [pc, n + np.arange(ns)]
        self._r_iu = (pr, pc)
        Pr, self._pr_perm = csc_with_map(
            np.concatenate(r_rows), np.concatenate(r_cols), np.ones(len(pr) + ns), (nr, nr)
        )
        # rows: the soft rows (their a_0 entries, then their slack), then the torque rows
        soft_a = np.isin(self._A_rows, self._soft_rows) & (self._A_cols < n)
        self._r_soft_entries = np.flatnonzero(soft_a)
        # the soft rows in metres (radians for the joint barrier), so that one slack weight fits
        # them all: barrier rows / (alpha0 alpha1), next-tick rows * dt^2 / 2
        scale = np.ones(self.n_rows)
        scale[slice(*self.groups["barrier"])] = 1.0 / np.prod(self.s.barrier_gains)
        scale[slice(*self.groups["next_tick"])] = 0.5 * self.dt * self.dt
        scale[slice(*self.groups["joint_barrier"])] = 1.0 / np.prod(self.s.joint_barrier_gains)
        self._r_row_scale = scale[self._soft_rows]
        self._r_entry_scale = scale[self._A_rows[soft_a]]
        local_row = {int(r): k for k, r in enumerate(self._soft_rows)}
        ar = [np.array([local_row[int(r)] for r in self._A_rows[soft_a]], dtype=int), np.arange(ns)]
        ac = [self._A_cols[soft_a], n + np.arange(ns)]
        lo = self.groups["torque"][0]
        tq = (self._A_rows >= lo) & (self._A_rows < lo + n)
        self._r_torque_entries = np.flatnonzero(tq)
        ar.append(ns + self._A_rows[tq] - lo)
        ac.append(self._A_cols[tq])
        n_entries = sum(len(x) for x in ar)
        Ar, self._ar_perm = csc_with_map(
            np.concatenate(ar), np.concatenate(ac), np.ones(n_entries), (ns + n, nr)
        )
        s = self.s
        opts = dict(
            verbose=False,
            eps_abs=s.eps_abs,
            eps_rel=s.eps_rel,
            max_iter=s.max_iter,
            polishing=s.polish,
            warm_starting=True,
            adaptive_rho=True,
            rho=s.rho,
            adaptive_rho_interval=s.adaptive_rho_interval,
            check_termination=10,
        )
        inf = np.full(self.n_rows, np.inf)
        self._solver = osqp.OSQP()
        self._solver.setup(P, np.zeros(self.nx), A, -inf, inf, **opts)
        self._relaxed = osqp.OSQP()
        # tiny and well conditioned: its own tolerances and iteration limit. It is feasible by
        # construction (free slacks, only torque rows hard), so OSQP's infeasibility test is
        # made all but impossible: deep inside a wall the slacks are huge, and the default
        # tolerances then mistake slow progress for a certificate of infeasibility
        opts.update(
            polishing=False,
            eps_abs=1e-7,
            eps_rel=1e-7,
            max_iter=2000,
            eps_prim_inf=1e-12,
            eps_dual_inf=1e-12,
        )
        self._relaxed.setup(
            Pr, np.zeros(nr), Ar, -np.full(ns + n, np.inf), np.full(ns + n, np.inf), **opts
        )
        # per-tick buffers
        N, n = s.horizon, self.n
        m = len(self._pts)
        self._Pk = np.zeros((N + 1, m, 3))
        self._Jk = np.zeros((N + 1, m, 3, n))
        self._M0 = np.zeros((n, n))
        self._lower = np.tril_indices(n, -1)  # CRBA fills the upper triangle: mirror it
        self._h0 = np.zeros(n)
        self._eye = np.eye(n)
        self._eye_task = np.eye(len(self.task_axes))
        self._torque_rows = np.zeros((N, n, 3 * n))  # [M | dtau/dv | dtau/dq] per stage
        self._torque_at = np.zeros((N, n))  # torque of the linearisation point, minus the rows
        self._c = np.zeros(self.nx)
        self._l = np.zeros(self.n_rows)
        self._u = np.zeros(self.n_rows)
        self._PAA = np.zeros((N, n, n))
        self._PAV = np.zeros((max(N - 1, 0), n, n))
        self._PVV = np.zeros((N, n, n))
        self._PDD = np.zeros((N, n, n))
        self._Avar = np.zeros(self._n_var)
        self._Ax_full = self._A_vals.copy()

    # ------------------------------------------------------------------ the tick
    def reset(self) -> None:
        """Forget the previous tick (the next one starts from a straight-line linearisation)."""
        self._t_prev = None
        self._x_prev = None
        self._a_applied = None

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Simulation policy form: ``torque(q, v, t=t)`` along the ``reference``."""
        return self.torque(q, v, t=t)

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
        """Joint torques (N m), shape (nv,), for the measured state at time ``t`` (s).

        Args:
            q: Configuration (rad), shape (nq,).
            v: Joint velocity (rad/s), shape (nv,).
            x_ref: The tool reference now (m), (3,); the knots extrapolate it with constant
                acceleration. Default: the ``reference`` path sampled along the horizon.
            xd_ref: Its velocity (m/s), (3,); default 0.
            xdd_ref: Its acceleration (m/s^2), (3,); default 0.
            t: Time (s): for the reference path and moving obstacles.
            q_ref: A joint-space reference (rad), (nq,), replacing the Cartesian task on this
                tick (e.g. to leave a singular start configuration, as the thesis's hold phase
                does); distance and limit rows still apply.
            v_ref: Its velocity (rad/s), (nv,); default 0.
            a_ref: Its acceleration (rad/s^2), (nv,); default 0.
            check: Validate the inputs (a loop producing its own arrays may pass False).

        Raises:
            InvalidParameter: bad input (NaN, shape), or no reference at all.
            SolverFailure: in ``strict`` mode, when the QP fails.
        """
        started = time.perf_counter()
        r = self.robot
        if check:
            q, v = r.check_configuration(q), r.check_velocity(v)
            t = as_scalar("t", t)
        joint = q_ref is not None
        if joint:
            q_ref = r.check_configuration(q_ref, "q_ref")
            v_ref = np.zeros(self.n) if v_ref is None else r.check_velocity(v_ref, "v_ref")
            a_ref = np.zeros(self.n) if a_ref is None else r.check_velocity(a_ref, "a_ref")
        elif x_ref is None and self.reference is None:
            raise InvalidParameter("x_ref", None, "a (3,) tool reference, or reference= at init")
        elif x_ref is not None:
            x_ref = as_vector("x_ref", x_ref, 3)
            xd_ref = np.zeros(3) if xd_ref is None else as_vector("xd_ref", xd_ref, 3)
            xdd_ref = np.zeros(3) if xdd_ref is None else as_vector("xdd_ref", xdd_ref, 3)

        xbar = self._linearisation(q, v, t)
        self._kinematics(q, v, xbar)
        self._fill_cost(q, v, t, xbar, joint, (x_ref, xd_ref, xdd_ref), (q_ref, v_ref, a_ref))
        d_now = self._fill_rows(q, v, t, xbar)
        x, info = self._solve_chain(xbar)
        a0 = x[: self.n] if x is not None else None
        self._a_applied = None if a0 is None else a0.copy()
        if a0 is not None:
            tau = pin.rnea(self.model, self.data, q, v, a0)
            tau = np.clip(tau, -self.torque_limit, self.torque_limit)
            self._x_prev = x
        else:
            tau = self._brake(v)
            self._x_prev = None
        self._t_prev = t
        self.ticks += 1
        self.failures[info["fallback"]] += 1
        p_tool = self._Pk[0, 0]
        ref_now = self._ref_now
        info.update(
            {
                "min_distance": float(d_now.min()) if d_now.size else np.inf,
                "task_error": float(np.linalg.norm((p_tool - ref_now) * self._axis_w))
                if ref_now is not None
                else 0.0,
                "tick_time": time.perf_counter() - started,
            }
        )
        self.diagnostics = info
        return tau

    # ------------------------------------------------------------------ pieces of the tick
    def _linearisation(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        """The previous solution shifted to this tick, re-integrated from (q, v): (nx,)."""
        n, N = self.n, self.s.horizon
        xbar = np.zeros(self.nx)
        A = np.zeros((N, n))
        if self._x_prev is not None and self._t_prev is not None:
            shift = t - self._t_prev
            if 0.0 < shift <= self.tau[-1]:
                prev = self._x_prev[: N * n].reshape(N, n)
                starts = self._starts
                idx = np.searchsorted(starts, starts + shift, side="right") - 1
                A[:] = prev[np.clip(idx, 0, N - 1)]
        xbar[: N * n] = A.ravel()
        dq, vk = np.zeros(n), v.copy()
        for k in range(N):
            hk = self.h[k]
            dq = dq + hk * vk + 0.5 * hk * hk * A[k]
            vk = vk + hk * A[k]
            xbar[self.iq[k + 1] : self.iq[k + 1] + n] = dq
            xbar[self.iv[k + 1] : self.iv[k + 1] + n] = vk
        return xbar

    def _kinematics(self, q: np.ndarray, v: np.ndarray, xbar: np.ndarray) -> None:
        """Tool and point positions and Jacobians at q and at every knot; M and h per stage."""
        model, data, pts, n, N = self.model, self.data, self._pts, self.n, self.s.horizon
        # now: first-order kinematics, bias accelerations, dynamics
        pin.forwardKinematics(model, data, q, v, np.zeros(n))
        self._bias = pts.bias_accelerations(data)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        pts.update(data)
        self._Pk[0], self._Jk[0] = pts.positions, pts.jacobians
        M = pin.crba(model, data, q)
        self._M0[:] = M
        self._M0[self._lower] = M.T[self._lower]  # M may be Pinocchio's own buffer
        self._h0[:] = pin.nonLinearEffects(model, data, q, v)
        self._torque_at[0] = self._h0
        for k in range(1, N + 1):
            dq = xbar[self.iq[k] : self.iq[k] + n]
            qk = pin.integrate(model, q, dq)
            pin.computeJointJacobians(model, data, qk)
            pin.updateFramePlacements(model, data)
            pts.update(data)
            self._Pk[k], self._Jk[k] = pts.positions, pts.jacobians
            if k < N:
                # the torque of stage k linearised in (a_k, v_k, delta_k) about the plan
                vk = xbar[self.iv[k] : self.iv[k] + n]
                ak = xbar[self.ia[k] : self.ia[k] + n]
                dq_, dv_, da_ = pin.computeRNEADerivatives(model, data, qk, vk, ak)
                M = da_.copy()  # da_ may be Pinocchio's own buffer: never written
                M[self._lower] = da_.T[self._lower]
                rows = self._torque_rows[k]
                rows[:, :n], rows[:, n : 2 * n], rows[:, 2 * n :] = M, dv_, dq_
                tau_bar = pin.rnea(model, data, qk, vk, ak)
                self._torque_at[k] = tau_bar - M @ ak - dv_ @ vk - dq_ @ dq

    def _targets(self, t: float, sample: tuple) -> tuple[tuple, np.ndarray, np.ndarray]:
        """Tool reference now (p, v, a), and its positions and velocities at the knots (N, 3)."""
        x_ref, xd_ref, xdd_ref = sample
        if x_ref is None:
            ref = self.reference
            p0, v0, a0 = ref.sample(t)
            rows = [ref.sample(t + tk) for tk in self.tau]
            knots = np.array([r[0] for r in rows])
            speeds = np.array([r[1] for r in rows])
        else:
            p0, v0, a0 = x_ref, xd_ref, xdd_ref
            tau = self.tau[:, None]
            knots = p0 + v0 * tau + 0.5 * a0 * tau * tau
            speeds = v0 + a0 * tau
        return (p0, v0, a0), knots, speeds

    def _fill_cost(self, q, v, t, xbar, joint, cart, jref) -> None:
        s, n, N = self.s, self.n, self.s.horizon
        Pk, Jk = self._Pk, self._Jk
        PAA, PAV, PVV, PDD, c = self._PAA, self._PAV, self._PVV, self._PDD, self._c
        PAA[:] = 0.0
        PAV[:] = 0.0
        PVV[:] = 0.0
        PDD[:] = 0.0
        c[:] = 0.0
        eye = self._eye
        w = self._axis_w
        J0 = Jk[0, 0]
        v_tool = J0 @ v
        if joint:
            q_ref, v_ref, a_ref = jref
            e0 = _capped(pin.difference(self.model, q, q_ref), s.max_joint_error)
            ed0 = v_ref - v
            a_star = a_ref + self.joint_kv * ed0 + self.joint_kp * e0
            PAA[0] += 2.0 * s.acceleration_weight * eye
            c[:n] -= 2.0 * s.acceleration_weight * a_star
            self._task0 = (eye, np.ones(n), a_star)
            phi = self._phi_joint
            for k in range(1, N + 1):
                tk = self.tau[k - 1]
                e = phi[k - 1, :, 0, 0] * e0 + phi[k - 1, :, 0, 1] * ed0
                e_dot = phi[k - 1, :, 1, 0] * e0 + phi[k - 1, :, 1, 1] * ed0
                target = e0 + v_ref * tk + 0.5 * a_ref * tk * tk - e
                wk = self.knot_weight[k - 1]
                wv = wk * s.velocity_weight
                PDD[k - 1] += 2.0 * wk * eye
                c[self.iq[k] : self.iq[k] + n] -= 2.0 * wk * target
                PVV[k - 1] += 2.0 * wv * eye
                c[self.iv[k] : self.iv[k] + n] -= 2.0 * wv * (v_ref + a_ref * tk - e_dot)
            self._ref_now = None
        else:
            (p0, v0, acc0), knots, speeds = self._targets(t, cart)
            self._ref_now = p0
            raw = p0 - Pk[0, 0]
            e0 = _capped(raw, s.max_task_error)
            knots = knots - (raw - e0)  # a far reference is dragged to within the cap
            ed0 = v0 - v_tool
            x_star = acc0 + self.kv * ed0 + self.kp * e0
            WJ = w[:, None] * J0
            self._task0 = (J0, w, x_star - self._bias[0])
            PAA[0] += 2.0 * s.acceleration_weight * (J0.T @ WJ)
            c[:n] += 2.0 * s.acceleration_weight * (WJ.T @ (self._bias[0] - x_star))
            if s.horizon == 1:  # reactive: the knot follows the PD command x_star exactly
                tau = self.tau[:, None]
                knots = Pk[0, 0] + v_tool * tau + 0.5 * x_star * tau * tau
                speeds = v_tool + x_star * tau
            goals, speeds = self._project_goals(knots, speeds, t)
            for k in range(1, N + 1):
                Jt = Jk[k, 0]
                WJt = w[:, None] * Jt
                JWJ = Jt.T @ WJt
                dbar = xbar[self.iq[k] : self.iq[k] + n]
                wk = self.knot_weight[k - 1]
                wv = wk * s.velocity_weight
                PDD[k - 1] += 2.0 * wk * JWJ
                resid = Pk[k, 0] - Jt @ dbar - goals[k - 1]
                c[self.iq[k] : self.iq[k] + n] += 2.0 * wk * (WJt.T @ resid)
                PVV[k - 1] += 2.0 * wv * JWJ
                c[self.iv[k] : self.iv[k] + n] -= 2.0 * wv * (WJt.T @ speeds[k - 1])
        # smoothing of the applied acceleration from tick to tick (no bang-bang chatter)
        if s.smoothing_weight > 0.0 and self._a_applied is not None:
            PAA[0] += 2.0 * s.smoothing_weight * eye
            c[:n] -= 2.0 * s.smoothing_weight * self._a_applied
        # gradient projection on every stage, regularisation
        rows = list(self.task_axes)
        lam2 = s.task_damping**2
        grad_h = self._criterion_gradients(t)
        for k in range(N):
            Jt = Jk[k, 0][rows]
            Nk = eye - Jt.T @ np.linalg.solve(Jt @ Jt.T + lam2 * self._eye_task, Jt)
            rho = self.h[k] / s.horizon_step  # weights per unit time
            B = 2.0 * rho * s.nullspace_weight * (Nk.T @ Nk)
            PAA[k] += B + 2.0 * rho * s.regularization * eye
            goal = s.nullspace_gain * grad_h[k]
            if k == 0:
                c[:n] += B @ (s.nullspace_damping * v - goal)
            else:
                kd = s.nullspace_damping
                PAV[k - 1] += kd * B
                PVV[k - 1] += kd * kd * B
                c[self.ia[k] : self.ia[k] + n] -= B @ goal
                c[self.iv[k] : self.iv[k] + n] -= kd * (B @ goal)

    def _project_goals(
        self, goals: np.ndarray, speeds: np.ndarray, t: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The knot goals of the tool moved out of the obstacles (by the safety distance).

        For one wall this is the exact projection, the thesis's clipped path at the knots (a
        moved goal loses the normal part of its velocity); the hard rows then bind only where
        the dynamics make them, which keeps the QP well conditioned (a goal inside a wall makes
        the rows carry large multipliers).
        """
        if not self.obstacles:
            return goals, speeds
        goals, speeds = goals.copy(), speeds.copy()
        times = t + self.tau
        clear = self.s.safety_distance + self._tool_radius
        for ob in self.obstacles:
            d, g = ob.distance_field(goals[:, None, :], times)
            push = np.maximum(clear - d[:, 0], 0.0)
            goals += push[:, None] * g[:, 0]
            moved = push > 0.0
            normal = np.einsum("kc,kc->k", speeds, g[:, 0])
            speeds -= (moved * normal)[:, None] * g[:, 0]
        return goals, speeds

    def _criterion_gradients(self, t: float) -> np.ndarray:
        """``grad_q H`` at q and at knots 1..N-1, shape (N, nv)."""
        N, n = self.s.horizon, self.n
        out = np.zeros((N, n))
        if not self.obstacles:
            return out
        times = t + np.concatenate([[0.0], self.tau[: N - 1]])
        P = self._Pk[:N, 1:]
        J = self._Jk[:N, 1:]
        for ob in self.obstacles:
            d, g = ob.distance_field(P, times)
            d = d - self._radii[None, :]
            _, dH = clearance_criterion(d, self.s.influence_distance)  # (N, m)
            # grad H = sum_i dH_i J_i^T g_i
            out += np.einsum("km,kmj,kmjn->kn", dH, g, J)
        return out

    def _stage0_distance_terms(self, v: np.ndarray, t: float) -> tuple:
        """Every (point, obstacle) pair now, computed once per tick.

        Returns its distance, whether it is near (now, or within the horizon plus a braking
        time at its approach speed), its distance Jacobian row and the bounds of its barrier and
        next-tick rows on a_0; shapes (m, o) and (m, o, nv).
        """
        s, n, m, n_ob = self.s, self.n, len(self.points), len(self.obstacles)
        d_now, d_rate = np.zeros((m, n_ob)), np.zeros((m, n_ob))
        brow = np.zeros((m, n_ob, n))
        blo, nlo = np.zeros((m, n_ob)), np.zeros((m, n_ob))
        P0, J0, bias = self._Pk[0, 1:], self._Jk[0, 1:], self._bias[1:]
        a0g, a1g = s.barrier_gains
        dt = self.dt
        two_over_dt2 = 2.0 / (dt * dt)
        for i in range(m):
            pd = J0[i] @ v
            for j, ob in enumerate(self.obstacles):
                d, grad, ddot, dddot = ob.distance_terms(P0[i], pd, bias[i], t, self._radii[i])
                d_now[i, j], d_rate[i, j] = d, ddot
                brow[i, j] = grad @ J0[i]
                gap = d - s.safety_distance
                blo[i, j] = -dddot - (a0g + a1g) * ddot - a0g * a1g * gap
                nlo[i, j] = -dddot - (gap + ddot * dt) * two_over_dt2
        reach = d_now + np.minimum(d_rate, 0.0) * (self.tau[-1] + s.braking_time)
        near = (d_now < s.activation_distance) | (reach < s.activation_distance)
        return d_now, near, brow, blo, nlo

    def _fill_rows(self, q, v, t, xbar) -> np.ndarray:
        s, n, N = self.s, self.n, self.s.horizon
        lower, upper = self._l, self._u
        g = self.groups
        m = len(self.points)
        n_ob = len(self.obstacles)
        Pn = self.n_pairs
        # dynamics rhs: k = 0 rows carry h0 v and v
        lo, hi = g["dynamics"]
        rhs = self._dyn_rhs
        rhs[:] = 0.0
        rhs[:n] = self.h[0] * v
        rhs[n : 2 * n] = v
        lower[lo:hi] = rhs
        upper[lo:hi] = rhs
        Avar = self._Avar
        off = 0
        d_now, near_now, brow, blo, nlo = self._stage0_distance_terms(v, t)
        # knot distance rows
        lo, hi = g["knot_distance"]
        lower[lo:hi] = -np.inf
        upper[lo:hi] = np.inf
        if Pn:
            P = self._Pk[1:, 1:]  # (N, m, 3)
            J = self._Jk[1:, 1:]  # (N, m, 3, n)
            times = t + self.tau
            rows = np.zeros((N, m, n_ob, n))
            bound = np.zeros((N, m, n_ob))
            dist = np.zeros((N, m, n_ob))
            for j, ob in enumerate(self.obstacles):
                d, grad = ob.distance_field(P, times)
                dist[:, :, j] = d - self._radii[None, :]
                rows[:, :, j] = np.einsum("kmi,kmin->kmn", grad, J)
            dbar = xbar[self.iq[1] : self.iq[1] + N * n].reshape(N, n)
            bound = s.safety_distance - dist + np.einsum("kmon,kn->kmo", rows, dbar)
            # a pair's rows switch on when the plan brings it near, or when it is near now
            on = (dist < s.activation_distance) | near_now[None]
            Avar[off : off + N * Pn * n] = rows.reshape(-1)
            lower[lo:hi] = np.where(on, bound, -np.inf).reshape(-1)
            self._rows_on = int(on.sum())
            # terminal: the last knot must be able to brake before the obstacle, at a constant
            # deceleration over braking_time: d_N + (T_b / 2) d_dot_N >= d_s
            half = 0.5 * s.braking_time
            last = rows[-1].reshape(Pn, n)
            block = np.concatenate([last, half * last], axis=1)
            Avar[off + N * Pn * n : off + N * Pn * n + 2 * Pn * n] = block.reshape(-1)
            lo, hi = g["terminal"]
            v_last = xbar[self.iv[N] : self.iv[N] + n]
            stop = dist[-1] + half * np.einsum("mon,n->mo", rows[-1], v_last)
            on_last = (stop < s.activation_distance) | on[-1]
            lower[lo:hi] = np.where(on_last, bound[-1], -np.inf).reshape(-1)
            upper[lo:hi] = np.inf
            self._rows_on += int(on_last.sum())
        else:
            self._rows_on = 0
        off += N * Pn * n + 2 * Pn * n
        # second-order barrier and next-tick distance on a_0
        if Pn:
            lo, hi = g["barrier"]
            Avar[off : off + Pn * n] = brow.reshape(-1)
            lower[lo:hi] = np.where(near_now, blo, -np.inf).reshape(-1)
            upper[lo:hi] = np.inf
            lo, hi = g["next_tick"]
            Avar[off + Pn * n : off + 2 * Pn * n] = brow.reshape(-1)
            lower[lo:hi] = np.where(near_now, nlo, -np.inf).reshape(-1)
            upper[lo:hi] = np.inf
            self._rows_on += 2 * int(near_now.sum())
            self._pair_on[:] = near_now | on.any(axis=0) | on_last
        off += 2 * Pn * n
        # torque rows
        lo, hi = g["torque"]
        Avar[off : off + n * n] = self._M0.reshape(-1)
        Avar[off + n * n : off + n * n + (N - 1) * 3 * n * n] = self._torque_rows[1:].reshape(-1)
        lim = self._stage_limits
        lower[lo:hi] = (-lim - self._torque_at).reshape(-1)
        upper[lo:hi] = (lim - self._torque_at).reshape(-1)
        # joint position barrier on a_0
        lo, hi = g["joint_barrier"]
        b0, b1 = s.joint_barrier_gains
        with np.errstate(invalid="ignore"):
            brake = -(b0 + b1) * v
            lower[lo:hi] = np.where(
                np.isfinite(self.q_min), brake - b0 * b1 * (q - self.q_min), -np.inf
            )
            upper[lo:hi] = np.where(
                np.isfinite(self.q_max), brake + b0 * b1 * (self.q_max - q), np.inf
            )
        # joint position and velocity bounds at the knots
        lo, hi = g["joint_position"]
        lower[lo:hi] = np.tile(self.q_min - q, N)
        upper[lo:hi] = np.tile(self.q_max - q, N)
        lo, hi = g["joint_velocity"]
        lower[lo:hi] = np.tile(-self.v_max, N)
        upper[lo:hi] = np.tile(self.v_max, N)
        self._Ax_full[self._A_var] = Avar
        return d_now

    def _p_values(self) -> np.ndarray:
        iu, ju = self._iu, self._ju
        N = self.s.horizon
        parts = [self._PAA[:, iu, ju].ravel()]
        if N > 1:
            parts.append(self._PAV.reshape(-1))
        parts.append(self._PVV[:, iu, ju].ravel())
        parts.append(self._PDD[:, iu, ju].ravel())
        return np.concatenate(parts)

    def _solve_chain(self, xbar: np.ndarray) -> tuple[np.ndarray | None, dict[str, Any]]:
        Pv = self._p_values()
        Ax = self._Ax_full
        info: dict[str, Any] = {
            "conflicts": [],
            "rows_on": self._rows_on,
            "pair_state": self._pair_state(False),
        }
        # 1. the QP
        status, iters, solve_time, x = self._solve_main(Pv, Ax, xbar)
        violation, bad = self._check(x) if x is not None else (np.inf, [])
        if x is not None and violation <= 1.0:
            info.update(
                status=0,
                fallback="qp",
                osqp_status=status,
                iterations=iters,
                solve_time=solve_time,
                violation=violation,
                rows_binding=self._binding(),
                pair_state=self._pair_state(True),
                inaccurate=int(status != "solved"),
            )
            return x, info
        if x is not None:
            status = f"{status}, but rows missed: {', '.join(self.row_name(r) for r in bad[:3])}"
        if self.strict:
            raise SolverFailure(status, iters, [self.row_name(r) for r in bad])
        # 2. the previous tick's plan, shifted to now: it was planned to brake in time
        if self._x_prev is not None:
            miss, _ = self._check(xbar)
            if miss <= 1.0:
                info.update(
                    status=1,
                    fallback="previous",
                    osqp_status=status,
                    inaccurate=1,
                    iterations=iters,
                    solve_time=solve_time,
                    violation=miss,
                    rows_binding=0,
                    primary_status=status,
                )
                return xbar, info
        # 3. relaxed: the one-stage QP with soft distance rows
        status2, iters2, time2, a0, slack = self._solve_relaxed()
        if a0 is not None:
            x = np.zeros(self.nx)
            x[: self.n] = a0
            used = np.abs(slack) > self.s.check_tolerance  # slacks in m (rad)
            info.update(
                status=2,
                fallback="relaxed",
                osqp_status=status2,
                inaccurate=1,
                iterations=iters + iters2,
                solve_time=solve_time + time2,
                violation=self._check(x)[0],
                rows_binding=0,
                conflicts=[self.row_name(int(r)) for r in self._soft_rows[used]],
                primary_status=status,
            )
            return x, info
        info.update(
            status=3,
            fallback="brake",
            osqp_status=status2,
            inaccurate=1,
            iterations=iters + iters2,
            solve_time=solve_time + time2,
            violation=np.inf,
            rows_binding=0,
            primary_status=status,
        )
        return None, info

    def _solve_main(self, Pv, Ax, xbar):
        solver = self._solver
        D = self._D
        try:
            solver.update(
                q=self._c * D,
                l=self._l,
                u=self._u,
                Px=(Pv * self._p_scale)[self._p_perm],
                Ax=(Ax * self._a_scale)[self._a_perm],
            )
            solver.warm_start(x=xbar / D)
            res = solver.solve(raise_error=False)
        except Exception as exc:  # a solver fault must not escape the control loop
            return f"solver error: {exc}", 0, 0.0, None
        raise_if_interrupted(res.info.status_val)  # Ctrl-C during the solve: OSQP caught it
        info = res.info
        x = res.x
        ok = info.status_val in _USABLE and x is not None and np.all(np.isfinite(x))
        self._y = np.array(res.y) if ok and res.y is not None else None
        return info.status, int(info.iter), float(info.run_time), (np.array(x) * D if ok else None)

    def _solve_relaxed(self):
        """The one-stage fallback QP; returns (status, iterations, time, a_0 or None, slacks)."""
        n, ns, sc = self.n, self.n_slack, self.s.acceleration_scale
        Jt, w, target = self._task0
        wt = self.s.acceleration_weight  # the task is a tie-breaker next to the slacks
        H = 2.0 * wt * (Jt.T @ (w[:, None] * Jt)) + 2.0 * self.s.regularization * np.eye(n)
        c = -2.0 * wt * (Jt.T @ (w * target))
        iu, ju = self._r_iu
        ss = _SLACK_SCALE  # slacks solved in units of 0.1 mm, for the conditioning
        Pv = np.concatenate([H[iu, ju] * sc * sc, np.full(ns, 2.0 * self.s.slack_weight * ss * ss)])
        Ax = self._Ax_full
        Av = np.concatenate(
            [
                Ax[self._r_soft_entries] * (sc * self._r_entry_scale),
                np.full(ns, ss),
                Ax[self._r_torque_entries] * sc,
            ]
        )
        lo = self.groups["torque"][0]
        tq = slice(lo, lo + n)
        rs = self._r_row_scale
        lower = np.concatenate([self._l[self._soft_rows] * rs, self._l[tq]])
        upper = np.concatenate([self._u[self._soft_rows] * rs, self._u[tq]])
        solver = self._relaxed
        try:
            solver.update(
                q=np.concatenate([c * sc, np.zeros(ns)]),
                l=lower,
                u=upper,
                Px=Pv[self._pr_perm],
                Ax=Av[self._ar_perm],
            )
            res = solver.solve(raise_error=False)
        except Exception as exc:
            return f"solver error: {exc}", 0, 0.0, None, None
        raise_if_interrupted(res.info.status_val)
        info = res.info
        y = res.x
        if info.status_val != _SOLVED or y is None or not np.all(np.isfinite(y)):
            return info.status, int(info.iter), float(info.run_time), None, None
        a0 = np.array(y[:n]) * sc
        x = np.zeros(self.nx)
        x[:n] = a0
        if self._check(x, soft=True)[0] > 1.0:
            return (
                "relaxed solution misses the torque rows",
                int(info.iter),
                float(info.run_time),
                None,
                None,
            )
        return info.status, int(info.iter), float(info.run_time), a0, np.array(y[n:]) * ss

    def _check(self, x: np.ndarray, soft: bool = False) -> tuple[float, list[int]]:
        """The worst miss of a row acting on the applied ``a_0``, in units of its tolerance.

        Checked: the next-tick distance and barrier rows and the joint barrier (a miss of
        ``check_tolerance`` m or rad over one tick), and the first-stage torque rows
        (``torque_tolerance``, relative). With ``soft``, only the torque rows.
        """
        A = self._A
        A.data = self._Ax_full[self._a_perm]
        Ax = A @ x
        miss = np.maximum(np.maximum(self._l - Ax, Ax - self._u), 0.0) / self._tol
        if soft:
            miss = miss[self._torque0]
        bad = np.flatnonzero(miss > 1.0)
        if soft:
            bad = self._torque0[bad]
        return (float(miss.max()) if miss.size else 0.0), bad.tolist()

    def _binding(self) -> int:
        """Distance rows at their bound in the last solution: those with a non-zero multiplier."""
        if self._y is None:
            return 0
        lo, hi = self.groups["knot_distance"][0], self.groups["next_tick"][1]
        y = self._y[lo:hi]
        return int(np.sum(np.abs(y) > 1e-8 * (1.0 + np.abs(self._y).max())))

    def _pair_state(self, solved: bool) -> np.ndarray:
        """Per (point, obstacle) pair: 0 free, 1 rows on, 2 a row binding (needs ``solved``)."""
        state = self._pair_on.astype(np.int8).reshape(-1)
        if solved and self._y is not None and self.n_pairs:
            g, N, Pn = self.groups, self.s.horizon, self.n_pairs
            y = self._y
            tol = 1e-8 * (1.0 + np.abs(y).max())
            binding = np.zeros(Pn, dtype=bool)
            for name, stages in (
                ("knot_distance", N),
                ("terminal", 1),
                ("barrier", 1),
                ("next_tick", 1),
            ):
                lo, hi = g[name]
                binding |= (np.abs(y[lo:hi]) > tol).reshape(stages, Pn).any(axis=0)
            state[binding] = 2
        return state

    def _brake(self, v: np.ndarray) -> np.ndarray:
        """The last fallback: damped gravity compensation within the torque limits."""
        tau = self._h0 - self._M0 @ (self.s.brake_gain * v)
        return np.clip(tau, -self.torque_limit, self.torque_limit)

    # ------------------------------------------------------------------ introspection
    def clearance(self, q: Any, t: float = 0.0) -> tuple[float, np.ndarray]:
        """The gradient-projection criterion at ``q`` and time ``t`` (s): ``(H, grad_q H)``.

        ``H`` is :func:`clearance_criterion` over every (point, obstacle) pair; its gradient
        ``sum_i dH/dd_i J_d,i^T`` (shape (nv,), 1/rad) is the term the null-space cost ascends.
        """
        q = self.robot.check_configuration(q)
        P, J = self._pts.compute(q)
        H, grad = 0.0, np.zeros(self.n)
        for ob in self.obstacles:
            d, g = ob.distance_field(P[None, 1:], np.array([float(t)]))
            h, dH = clearance_criterion(d[0] - self._radii, self.s.influence_distance)
            H += h
            grad += np.einsum("m,mj,mjn->n", dH, g[0], J[1:])
        return H, grad

    def row_name(self, row: int) -> str:
        """A readable name of QP row ``row`` (e.g. ``"distance[knot 3, tool, wall]"``)."""
        n = self.n
        for group, (lo, hi) in self.groups.items():
            if lo <= row < hi:
                name, i = group, row - lo
                break
        else:
            raise InvalidParameter("row", row, f"a row index in [0, {self.n_rows})")
        n_ob = max(len(self.obstacles), 1)
        pairs = max(self.n_pairs, 1)
        if name in ("knot_distance", "barrier", "next_tick", "terminal"):
            k, pair = divmod(i, pairs) if name == "knot_distance" else (None, i)
            pt, ob = divmod(pair, n_ob)
            where = f"knot {k + 1}, " if k is not None else ""
            return f"{name}[{where}{self.points[pt].label}, {self.obstacles[ob].name}]"
        joint = self.robot.joint_names[i % n] if self.robot.joint_names else str(i % n)
        if name in ("joint_position", "joint_velocity", "torque", "dynamics"):
            return f"{name}[stage {i // n}, {joint}]"
        return f"{name}[{joint}]"


def common_arguments(
    ctl: Any,
    robot: Robot,
    settings: Any,
    settings_type: type,
    *,
    obstacles: Sequence[Obstacle],
    points: Sequence[Point] | None,
    kp: Any,
    kv: Any,
    dt: Any,
    reference: Path | None,
    task_axes: Sequence[int] | None,
    torque_limit: Any,
    joint_kp: Any,
    joint_kv: Any,
    strict: bool,
) -> None:
    """Check the arguments both on-line controllers take and set them on ``ctl``.

    Sets ``robot``, ``s`` (the settings), ``obstacles``, ``points`` (default the tool point),
    ``reference``, ``dt`` (s), ``n`` (nv), ``kp``, ``kv`` (Cartesian, (3,); ``kv`` defaults to
    ``2 sqrt(kp)``), ``joint_kp``, ``joint_kv`` ((nv,)), ``task_axes``, ``_axis_w`` (1 on the
    task axes, (3,)), ``strict`` and the limits of :func:`arm_limits`.

    Raises:
        InvalidParameter: the first bad argument, named.
    """
    ctl.robot = robot
    if not isinstance(settings, settings_type):
        raise InvalidParameter("settings", settings, f"a controllers.{settings_type.__name__}")
    ctl.s = settings
    ctl.obstacles = list(obstacles)
    for i, ob in enumerate(ctl.obstacles):
        if not isinstance(ob, Obstacle):
            raise InvalidParameter(f"obstacles[{i}]", ob, "an avoidance.Wall or Sphere")
    if reference is not None and not isinstance(reference, Path):
        raise InvalidParameter("reference", reference, "an avoidance.Path or None")
    ctl.reference = reference
    ctl.dt = as_scalar("dt", dt, low=0.0, high=0.1, low_open=True)
    ctl.kp = _task_gain("kp", kp)
    ctl.kv = 2.0 * np.sqrt(ctl.kp) if kv is None else _task_gain("kv", kv)
    n = ctl.n = robot.nv
    ctl.joint_kp = _joint_gain("joint_kp", joint_kp, ctl.kp, n)
    ctl.joint_kv = (
        2.0 * np.sqrt(ctl.joint_kp)
        if joint_kv is None and joint_kp is not None
        else _joint_gain("joint_kv", joint_kv, ctl.kv, n)
    )
    axes = (0, 1, 2) if task_axes is None else tuple(task_axes)
    if not axes or any(a not in (0, 1, 2) for a in axes) or len(set(axes)) != len(axes):
        raise InvalidParameter("task_axes", task_axes, "distinct indices among 0, 1, 2")
    ctl.task_axes = axes
    ctl._axis_w = np.zeros(3)
    ctl._axis_w[list(axes)] = 1.0
    ctl.points = list(points) if points is not None else [tool_point(robot)]
    ctl.strict = bool(strict)
    ctl.torque_limit, ctl.q_min, ctl.q_max, ctl.v_max = arm_limits(robot, torque_limit)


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


def _capped(x: np.ndarray, cap: float) -> np.ndarray:
    """``x`` scaled down to norm ``cap`` if longer (a saturated error)."""
    norm = float(np.linalg.norm(x))
    return x * (cap / norm) if norm > cap else x


def _task_gain(name: str, value: Any) -> np.ndarray:
    array = np.asarray(value, dtype=float) if not isinstance(value, (str, bytes)) else None
    valid = "a positive finite scalar or a (3,) vector (Cartesian axes)"
    if array is None or array.ndim > 1 or (array.ndim == 1 and array.shape != (3,)):
        raise InvalidParameter(name, value, valid)
    vec = np.broadcast_to(array, (3,)).astype(float)
    if not np.all(np.isfinite(vec)) or np.any(vec <= 0.0):
        raise InvalidParameter(name, value, valid)
    return vec.copy()


def _joint_gain(name: str, value: Any, task: np.ndarray, n: int) -> np.ndarray:
    if value is None:
        return np.full(n, float(task.mean()))
    array = np.asarray(value, dtype=float) if not isinstance(value, (str, bytes)) else None
    valid = f"a positive finite scalar or a ({n},) vector"
    if array is None or array.ndim > 1 or (array.ndim == 1 and array.shape != (n,)):
        raise InvalidParameter(name, value, valid)
    vec = np.broadcast_to(array, (n,)).astype(float)
    if not np.all(np.isfinite(vec)) or np.any(vec <= 0.0):
        raise InvalidParameter(name, value, valid)
    return vec.copy()
