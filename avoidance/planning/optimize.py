r"""``"global-optimize"``: trajectory optimisation over the whole motion, a sequential QP.

Variables: joint positions, velocities and accelerations at every control tick, tied by the exact
double-integrator steps that a computed-torque loop with a zero-order-hold torque reproduces
(:math:`q_{k+1} = q_k + v_k\,dt + a_k\,dt^2/2`, :math:`v_{k+1} = v_k + a_k\,dt`), so the tracking
loop follows the plan without lag (:mod:`.structure`). Cost: tool distance to the (unclipped)
reference (Gauss-Newton linearised), acceleration (smoothness), a posture term and a proximal term
on the step. Constraints: the linearised distance of every checked point at every tick and at
the middle of every tick, at least ``margin``, from every wall, sphere and solid (as they stand
when it plans); joint position limits; rest at the start. Iterated (Levenberg-Marquardt on the
proximal weight) until the distance constraints hold on the non-linearised model, at every tick and
at ``check_factor`` times finer sampling. It keeps whole-arm points clear and works for redundant
arms, where ``"global-clip"`` cannot. Every QP is solved by an
:class:`~avoidance.qp.OsqpWorkspace`, one per mode, set up once (:mod:`.subproblem`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from avoidance.geometry import Obstacle, Point, Wall
from avoidance.paths import Clipped, Path
from avoidance.planning.clip import grid, initial_configurations
from avoidance.planning.result import Plan, PlanningError
from avoidance.planning.rows import CapsuleRows, PointRows, RowsSideBySide
from avoidance.planning.structure import OptimizeStructure
from avoidance.planning.subproblem import Subproblems
from avoidance.points import PointSet
from avoidance.trajectory import JointTrajectory, central_differences
from robots.errors import InvalidParameter
from robots.robot import Robot
from robots.settings import check_settings, setting

__all__ = ["OptimizeSettings", "SequentialQP"]


@dataclass(frozen=True)
class OptimizeSettings:
    """Weights and tolerances of ``"global-optimize"``.

    Attributes:
        position_scale: Tool deviation (m) that costs as much as ``acceleration_scale``.
        acceleration_scale: Joint acceleration (rad/s^2) that costs as much as
            ``position_scale``; smaller values smooth more (and deviate more at corners).
        step_scale: Joint step (rad) per tick and SQP iteration that costs as much as
            ``position_scale`` at first (the proximal term, relaxed by 3 after every accepted
            step and stiffened by 10 after a rejected one).
        posture_scale: Distance (rad) from the initial guess that costs as much; it fixes the
            self-motion of redundant arms.
        max_iterations: SQP iterations at most.
        violation_tol: Distance (m) below ``margin`` still accepted as converged.
        step_tol: SQP stops when no joint moves more than this (rad) and the walls are clear.
        check_factor: Samples per control tick for the final clearance check.
        eps: OSQP's absolute and relative tolerance.
        slack_penalty: Cost per metre of violation of a linearised wall row and second of
            trajectory (exact L1 penalty; large enough never to be cheaper than clearing).
    """

    position_scale: float = setting(1e-3, "positive", "m")
    acceleration_scale: float = setting(2e3, "positive", "rad/s^2")
    step_scale: float = setting(1.0, "positive", "rad")
    posture_scale: float = setting(0.1, "positive", "rad")
    max_iterations: int = setting(10, "count")
    violation_tol: float = setting(1e-6, "positive", "m")
    step_tol: float = setting(1e-5, "positive", "rad")
    check_factor: int = setting(10, "count")
    eps: float = setting(1e-8, "positive")
    slack_penalty: float = setting(1e6, "positive", "1/(m s)")

    def __post_init__(self) -> None:
        check_settings(self)


class SequentialQP:
    """The sparse SQP of ``"global-optimize"`` (see the module docstring)."""

    def __init__(
        self,
        robot: Robot,
        path: Path,
        obstacles: Sequence[Obstacle],
        points: Sequence[Point],
        dt: float,
        hold: float,
        branch: str | None,
        q_start: np.ndarray | None,
        margin: float,
        settings: OptimizeSettings,
        geometry: Any = None,
        self_collision: bool = False,
    ) -> None:
        if robot.nq != robot.nv:
            raise InvalidParameter(
                "robot",
                robot.name,
                "an arm with nq == nv for 'global-optimize' (no continuous joints stored as "
                "cos/sin)",
            )
        self.robot, self.path, self.dt, self.hold = robot, path, dt, hold
        walls = [o for o in obstacles if isinstance(o, Wall)]
        self.obstacles = walls + [o for o in obstacles if not isinstance(o, Wall)]  # rows' order
        self.margin, self.s = margin, settings
        self.clear = _clearance_rows(
            robot, points, geometry, self_collision, self.obstacles, margin
        )
        self.tool = PointSet(robot, None)
        self.n = robot.nv
        self.t = grid(path.duration, dt)
        self.K = len(self.t) - 1
        self.ref, _, _ = path.sample_many(self.t)
        clear = Clipped(path, self.obstacles, clearance=margin + self.clear.radius, solids=True)
        targets, _, _ = clear.sample_many(self.t)
        self.q_guess = initial_configurations(robot, targets, branch, q_start, clear)
        self.layout = OptimizeStructure(self.K, self.n, self.clear.count)
        s = settings
        self.subproblems = Subproblems(self.layout, s.eps, s.slack_penalty * dt)
        self.workspaces = self.subproblems.workspaces  # one OSQP per mode
        self.wp = dt / s.position_scale**2
        self.ww = dt / (s.acceleration_scale * dt * dt) ** 2  # w = a dt^2
        self.wpost = dt / s.posture_scale**2
        self.posture = self.q_guess.copy()

    # ------------------------------------------------------------------ the iterate
    def _split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, scaled velocities and scaled accelerations of ``x``."""
        n, K = self.n, self.K
        q = x[: (K + 1) * n].reshape(K + 1, n)
        u = x[(K + 1) * n : 2 * (K + 1) * n].reshape(K + 1, n)
        w = x[2 * (K + 1) * n : self.layout.nx].reshape(K, n)
        return q, u, w

    def _mid(self, x: np.ndarray) -> np.ndarray:
        q, u, w = self._split(x)
        return q[:-1] + 0.5 * u[:-1] + 0.125 * w  # the parabola at mid-interval

    def _kinematics(self, qs: np.ndarray, pts: PointSet) -> tuple[np.ndarray, np.ndarray]:
        """Positions and Jacobians of ``pts`` at every row of ``qs``."""
        p = np.zeros((len(qs), len(pts), 3))
        J = np.zeros((len(qs), len(pts), 3, self.n))
        for k, qk in enumerate(qs):
            p[k], J[k] = pts.compute(qk)
        return p, J

    def _merit(self, x: np.ndarray) -> tuple[float, float]:
        """The nonlinear merit of ``x`` and its worst wall violation (m).

        The merit is the objective plus the L1 penalty on violations of ``margin`` at the
        knots and mid-intervals.
        """
        q, _, w = self._split(x)
        err = np.array([self.tool.positions_at(qk)[0] for qk in q]) - self.ref
        cost = self.wp * float(np.sum(err**2)) + self.ww * float(np.sum(w**2))
        cost += self.wpost * float(np.sum((q - self.posture) ** 2))
        if not self.clear.count:
            return cost, 0.0
        (dk, mk), (dm, mm) = (self.clear.sample(qs) for qs in (q, self._mid(x)))
        need_k, need_m = self.clear.needed(mk, mm)
        short_k, short_m = np.maximum(0.0, need_k - dk), np.maximum(0.0, need_m - dm)
        viol = float(short_k.sum() + short_m.sum())
        worst = max(float(short_k.max()), float(short_m.max()))
        return cost + self.s.slack_penalty * self.dt * viol, worst

    # ------------------------------------------------------------------ one QP
    def _linearised_rows(self, x: np.ndarray, qbar: np.ndarray) -> tuple:
        """The entries and bounds of the rows linearised at the iterate."""
        L, K = self.layout, self.K
        qmid = self._mid(x)
        g, dist, pk = self.clear.rows(qbar)
        gm, distm, pm = self.clear.rows(qmid)
        need_knot, need_mid = self.clear.needed(pk, pm)
        lb_knot = (need_knot - (dist - np.einsum("krn,kn->kr", g, qbar))).ravel()
        lb_mid = (need_mid - (distm - np.einsum("krn,kn->kr", gm, qmid))).ravel()
        coef = L.values.copy()
        nk = g.size
        coef[L.coef_start : L.coef_start + nk] = g.ravel()
        gm3 = np.concatenate([gm, 0.5 * gm, 0.125 * gm], axis=-1)  # q, u, w blocks
        coef[L.coef_start + nk : L.coef_start + nk + gm3.size] = gm3.ravel()
        lower = np.tile(self.robot.lower_position_limit, K + 1)
        upper = np.tile(self.robot.upper_position_limit, K + 1)
        l_vec = np.concatenate([np.zeros(L.n_eq), lower, lb_knot, lb_mid])
        u_vec = np.concatenate([np.zeros(L.n_eq), upper, np.full(L.n_wall_rows, np.inf)])
        return coef, l_vec, u_vec

    def _gauss_newton(self, qbar: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tool tracking's Hessian blocks (K+1, n, n) and linear term (K+1, n) at ``qbar``."""
        tool_p, tool_J = self._kinematics(qbar, self.tool)
        tool_p, tool_J = tool_p[:, 0], tool_J[:, 0]
        JtJ = np.einsum("kci,kcj->kij", tool_J, tool_J)
        b = tool_p - np.einsum("kci,ki->kc", tool_J, qbar) - self.ref
        base_P = 2.0 * self.wp * JtJ + 2.0 * self.wpost * np.eye(self.n)[None]
        base_c = (
            2.0 * self.wp * np.einsum("kci,kc->ki", tool_J, b) - 2.0 * self.wpost * self.posture
        )
        return base_P, base_c

    def _cost(self, base_P, base_c, qbar, mu) -> tuple[np.ndarray, np.ndarray]:
        """``P`` values (entries' order) and ``q`` with the proximal weight ``mu``."""
        K, n, L = self.K, self.n, self.layout
        Pq = base_P + 2.0 * mu * np.eye(n)[None]
        p_vals = np.concatenate(
            [
                Pq[:, L.triu[0], L.triu[1]].ravel(),
                np.full(K * n, 2.0 * self.ww),
                np.full((K + 1) * n, 1e-12),
            ]
        )
        c = np.zeros(L.nx)
        c[: (K + 1) * n] = (base_c - 2.0 * mu * qbar).ravel()
        return p_vals, c

    # ------------------------------------------------------------------ the iterations
    def _start(self) -> np.ndarray:
        """The first iterate: the initial guess, velocities and accelerations by differences."""
        n, K, dt = self.n, self.K, self.dt
        qbar = self.q_guess
        x = np.zeros(self.layout.nx)
        x[: (K + 1) * n] = qbar.ravel()
        v0, a0 = central_differences(qbar, dt)
        v0[0] = 0.0
        x[(K + 1) * n : 2 * (K + 1) * n] = (v0 * dt).ravel()
        x[2 * (K + 1) * n :] = (a0[:-1] * dt * dt).ravel()
        return x

    def _iteration(self, x, merit: float, mu: float, history: list) -> tuple:
        """One SQP iteration: up to 8 attempts with a stiffening proximal weight.

        Returns ``(x, merit, worst, step, mu, accepted)``.
        """
        s = self.s
        mu_min, mu_max = 1e-3 / s.step_scale**2, 1e8 / s.step_scale**2
        qbar = self._split(x)[0].copy()
        coef, l_vec, u_vec = self._linearised_rows(x, qbar)
        base_P, base_c = self._gauss_newton(qbar)
        for _attempt in range(8):
            p_vals, c = self._cost(base_P, base_c, qbar, mu)
            x_new, info = self.subproblems.solve("plain", p_vals, c, coef, l_vec, u_vec, x)
            if x_new is None:
                history.append(info | {"accepted": False, "proximal": mu})
                x_new, info = self.subproblems.solve("elastic", p_vals, c, coef, l_vec, u_vec, x)
            if x_new is None:
                history.append(info | {"accepted": False, "proximal": mu})
                mu = min(10.0 * mu, mu_max)
                continue
            new_merit, new_worst = self._merit(x_new)
            step = float(np.max(np.abs(self._split(x_new)[0] - qbar)))
            ok = new_merit <= merit * (1.0 + 1e-12) or step <= s.step_tol
            history.append(
                info
                | {
                    "accepted": ok,
                    "proximal": mu,
                    "violation": new_worst,
                    "step": step,
                    "merit": new_merit,
                }
            )
            if ok:
                return x_new, new_merit, new_worst, step, max(mu / 3.0, mu_min), True
            mu = min(10.0 * mu, mu_max)
        return x, merit, np.inf, np.inf, mu, False

    def run(self, started: float) -> Plan:
        """Run the sequential QP with a Levenberg-Marquardt proximal term.

        A step that does not lower the nonlinear merit (objective plus L1 penalty on wall
        violations) is rejected and retried with a stiffer proximal weight; an accepted one
        relaxes it. A linearisation the plain QP cannot meet is solved in elastic mode.
        """
        s = self.s
        x = self._start()
        mu = 1.0 / s.step_scale**2  # proximal weight per tick, adapted
        merit = np.inf  # the guess is no consistent double integrator
        history: list[dict] = []
        status = "max_iterations"
        for _ in range(s.max_iterations):
            x, merit, worst, step, mu, accepted = self._iteration(x, merit, mu, history)
            if not accepted:
                status = "no step lowers the merit"
                break
            if worst <= s.violation_tol and step <= s.step_tol:
                status = "solved"
                break
        return self._finish(x, status, history, started)

    def _finish(self, x: np.ndarray, status: str, history: list, started: float) -> Plan:
        """The plan of the last iterate, checked at ``check_factor`` times finer sampling."""
        s = self.s
        q, u, w = self._split(x)
        traj = _trajectory(self.t + self.hold, q, u, w, self.dt)
        clearance = self.clear.clearance(traj, s.check_factor)
        if clearance < 0.0:
            raise PlanningError("global-optimize", status, clearance, history)
        if status != "solved" and clearance >= self.margin - s.violation_tol:
            status = "solved"  # clear by the margin; only the step tolerance was not met
        elif status != "solved":
            short = 1e3 * (self.margin - clearance)
            status = f"{status}; clear, {short:.3g} mm short of the margin"
        iterations = sum(1 for h in history if h.get("accepted"))
        elapsed = time.perf_counter() - started
        return Plan(
            with_hold(traj, self.hold, self.dt),
            "global-optimize",
            self.margin,
            elapsed,
            iterations,
            clearance,
            status,
            history,
        )


def _trajectory(t: np.ndarray, q: np.ndarray, u: np.ndarray, w: np.ndarray, dt: float):
    """The joint trajectory of the scaled variables: ``v = u / dt``, ``a = w / dt^2``."""
    a = np.zeros_like(q)
    a[: len(w)] = w / (dt * dt)
    return JointTrajectory(t, q.copy(), u / dt, a)


def with_hold(traj: JointTrajectory, hold: float, dt: float) -> JointTrajectory:
    """``traj`` after ``hold`` s at rest at its start (the thesis's hold phase)."""
    steps = round(hold / dt)
    if steps == 0:
        return traj
    t = np.arange(steps) * dt
    q = np.repeat(traj.q[:1], steps, axis=0)
    zero = np.zeros((steps, q.shape[1]))
    return JointTrajectory(t, q, zero, zero.copy()).then(traj)


def _clearance_rows(
    robot: Robot,
    points: Sequence[Point] | None,
    geometry: Any,
    self_collision: bool,
    obstacles: list[Obstacle],
    margin: float,
) -> PointRows | CapsuleRows | RowsSideBySide:
    """The plan's clearance rows: the points', the capsules' or both side by side.

    The capsules' with ``geometry``; both when ``points`` are given with it.
    """
    if geometry is None:
        return PointRows(robot, points, obstacles, margin)
    capsules = CapsuleRows(robot, geometry, self_collision, obstacles, margin)
    if not points:
        return capsules
    return RowsSideBySide(PointRows(robot, points, obstacles, margin), capsules)
