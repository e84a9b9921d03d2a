r"""Global (off-line) avoidance: the whole joint trajectory is planned clear, then tracked.

The trajectory is planned before the motion starts (SPEC 5.2). Two methods, both returning a
:class:`Plan` whose :class:`~avoidance.trajectory.JointTrajectory` starts with the thesis's hold
phase (the path start held for ``hold`` s) and then follows the path:

``"global-clip"``
    The thesis's global technique, the baseline: the part of the Cartesian path that violates a
    wall is replaced by its projection on the wall (plus ``margin``), IK on one branch gives the
    joint reference, and its velocity and acceleration come from central differences on the
    control grid (SPEC 6.3), so the corners of the clipped path carry their feed-forward as
    one-step impulses. Only the tool point is kept clear; the arm needs a closed-form IK or is
    solved by numerical IK along the path.

``"global-optimize"``
    Trajectory optimisation over the whole motion as one sparse QP solved by OSQP, iterated as a
    sequential QP. Variables: joint positions, velocities and accelerations at every control
    tick, tied by the exact double-integrator steps that a computed-torque loop with a
    zero-order-hold torque reproduces
    (:math:`q_{k+1} = q_k + v_k\,dt + a_k\,dt^2/2`, :math:`v_{k+1} = v_k + a_k\,dt`), so the
    tracking loop follows the plan without lag. Cost: tool distance to the (unclipped) reference
    (Gauss-Newton linearised), acceleration (smoothness), and a proximal term on the step.
    Constraints: the linearised wall distance of every checked point at every tick and at the
    middle of every tick, at least ``margin``; joint position limits; rest at the start.
    Iterated until the distance constraints hold on the non-linearised model, at every tick and
    at ``check_factor`` times finer sampling. It keeps whole-arm points clear and works for
    redundant arms, where ``"global-clip"`` cannot.

The ``margin`` (m) covers the tracking error of the computed-torque loop.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import osqp

from avoidance.geometry import Point, Wall, tool_point
from avoidance.interrupts import raise_if_interrupted
from avoidance.joint_reference import JointReference, default_branch, ik_along, solve_ik
from avoidance.paths import Clipped, Path, thesis_reference
from avoidance.points import PointSet, wall_distances
from avoidance.qp.sparse import csc_with_map
from avoidance.trajectory import JointTrajectory, central_differences
from robots.errors import ArmguardError, InvalidParameter
from robots.robot import Robot
from robots.validate import as_scalar

__all__ = ["METHODS", "OptimizeSettings", "Plan", "PlanningError", "plan", "trajectory_clearance"]

METHODS = ("global-clip", "global-optimize")


class PlanningError(ArmguardError):
    """The planner could not find a trajectory clear of the walls.

    Attributes:
        method: The method that failed.
        status: The QP solver's status, or what went wrong.
        min_clearance: The best clearance reached (m; negative is inside a wall).
        history: Per SQP iteration, as in :attr:`Plan.history`.
    """

    def __init__(
        self, method: str, status: str, min_clearance: float, history: list | None = None
    ) -> None:
        self.method = method
        self.status = status
        self.min_clearance = float(min_clearance)
        self.history = list(history or [])
        super().__init__(
            f"{method}: no trajectory clear of the walls ({status}; best clearance "
            f"{min_clearance * 1e3:.4g} mm)"
        )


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

    position_scale: float = 1e-3
    acceleration_scale: float = 2e3
    step_scale: float = 1.0
    posture_scale: float = 0.1
    max_iterations: int = 10
    violation_tol: float = 1e-6
    step_tol: float = 1e-5
    check_factor: int = 10
    eps: float = 1e-8
    slack_penalty: float = 1e6


@dataclass(frozen=True)
class Plan:
    """A planned joint trajectory and how it was obtained.

    Attributes:
        trajectory: Hold phase then the motion, on the control grid.
        method: ``"global-clip"`` or ``"global-optimize"``.
        margin: Clearance planned for (m).
        planning_time: Wall-clock time of :func:`plan` (s).
        iterations: SQP iterations (0 for ``"global-clip"``).
        min_clearance: Smallest distance of a checked point to a wall along the trajectory,
            at every tick and ``check_factor`` times finer (m).
        status: ``"solved"`` or what stopped the iterations.
        history: Per SQP iteration: OSQP status, iterations, solve time (s), worst violation
            of the distance constraints (m) and largest joint step (rad).
    """

    trajectory: JointTrajectory
    method: str
    margin: float
    planning_time: float
    iterations: int
    min_clearance: float
    status: str
    history: list[dict] = field(default_factory=list)


def trajectory_clearance(
    robot: Robot,
    trajectory: JointTrajectory,
    walls: Sequence[Wall],
    points: Sequence[Point] | None = None,
    factor: int = 10,
) -> float:
    """Smallest signed distance (m) of ``points`` to ``walls`` along ``trajectory``.

    It is checked at every tick, and ``factor`` times per tick on the constant-acceleration
    parabolas between ticks wherever a point is within reach of a wall during that tick. An
    interval is refined when the clearance at either end is less than twice the distance
    the point travels over it plus 0.1 mm; farther from the walls no point can reach them
    within one tick.
    """
    if not walls:
        return float("inf")
    pts = PointSet(robot, points)
    pos = np.array([pts.positions_at(q) for q in trajectory.q])  # (N, m, 3)
    d = np.array([wall_distances(p, pts.radii, walls).min(axis=1) for p in pos])  # (N, m)
    worst = float(d.min())
    if len(trajectory.t) < 2 or factor <= 1:
        return worst
    travel = np.linalg.norm(np.diff(pos, axis=0), axis=2)  # (N-1, m)
    near = np.minimum(d[:-1], d[1:]) < 2.0 * travel + 1e-4
    s = np.arange(1, factor) / factor * trajectory.dt
    for k in np.flatnonzero(near.any(axis=1)):
        q, v, a = trajectory.q[k], trajectory.v[k], trajectory.a[k]
        for sk in s:
            p = pts.positions_at(q + v * sk + 0.5 * a * sk * sk)
            worst = min(worst, float(wall_distances(p, pts.radii, walls).min()))
    return worst


def plan(
    robot: Robot,
    path: Path,
    obstacles: Sequence[Wall],
    *,
    method: str = "global-optimize",
    points: Sequence[Point] | None = None,
    dt: float = 1e-3,
    hold: float = 0.0,
    branch: str | None = None,
    q_start: np.ndarray | None = None,
    margin: float | None = None,
    settings: OptimizeSettings | None = None,
) -> Plan:
    """Plan a joint trajectory that follows ``path`` with ``points`` clear of ``obstacles``.

    Args:
        robot: The arm.
        path: The tool reference (world, m); its start is held for ``hold`` s first.
        obstacles: Half-space walls. Off-line planning knows the obstacles beforehand: a moving
            wall is planned at its position at ``t = 0`` (the local controller is the answer
            to walls that move).
        method: ``"global-clip"`` or ``"global-optimize"``.
        points: Robot points kept clear (default: the tool point).
        dt: Control period (s): the grid of the plan.
        hold: Time the path start is held before the motion (s).
        branch: IK branch for the thesis arms (default the thesis's).
        q_start: Initial guess of the start configuration, for arms solved numerically.
        margin: Planned clearance (m); default 0 for ``"global-clip"`` (the thesis),
            2e-5 for ``"global-optimize"``.
        settings: Tuning of ``"global-optimize"``.

    Raises:
        InvalidParameter: bad arguments (unknown method, ``"global-clip"`` with other points
            than the tool point, ``dt <= 0``...).
        UnreachableError, SingularTargetError: the path leaves the workspace (IK).
        PlanningError: ``"global-optimize"`` found no clear trajectory.
    """
    started = time.perf_counter()
    if method not in METHODS:
        raise InvalidParameter("method", method, " or ".join(repr(m) for m in METHODS))
    dt = as_scalar("dt", dt, low=0.0, high=0.1, low_open=True)
    hold = as_scalar("hold", hold, low=0.0)
    walls = list(obstacles)
    if not all(isinstance(w, Wall) for w in walls):
        raise InvalidParameter("obstacles", obstacles, "a list of avoidance.Wall")
    # off-line: the walls as they are known when planning, at t = 0
    walls = [Wall(w.normal, w.offset_at(0.0), name=w.name) if w.moving else w for w in walls]
    points = list(points) if points is not None else [tool_point(robot)]
    if method == "global-clip":
        margin = 0.0 if margin is None else as_scalar("margin", margin, low=0.0)
        return _plan_clip(robot, path, walls, points, dt, hold, branch, q_start, margin, started)
    margin = 2e-5 if margin is None else as_scalar("margin", margin, low=0.0)
    settings = settings or OptimizeSettings()
    qp = _SequentialQP(robot, path, walls, points, dt, hold, branch, q_start, margin, settings)
    return qp.run(started)


# --------------------------------------------------------------------------- global-clip
def _grid(duration: float, dt: float) -> np.ndarray:
    steps = round(duration / dt)
    return np.arange(steps + 1) * dt


def _initial_configurations(
    robot: Robot,
    targets: np.ndarray,
    branch: str | None,
    q_start: np.ndarray | None,
    path: Path,
) -> np.ndarray:
    """Joint positions reaching ``targets`` (N, 3): closed-form IK if the arm has one."""
    if robot.analytic is not None and q_start is None:
        ref = JointReference(robot, path, branch=branch or default_branch(robot))
        return np.array([ref.position(p) for p in targets])
    q0 = robot.q0 if q_start is None else robot.check_configuration(q_start, "q_start")
    q0 = solve_ik(robot, targets[0], q0)
    return ik_along(robot, targets, q0)


def _plan_clip(robot, path, walls, points, dt, hold, branch, q_start, margin, started) -> Plan:
    tool = tool_point(robot)
    if any(p.frame != tool.frame or any(p.offset) for p in points):
        raise InvalidParameter(
            "points",
            [p.label for p in points],
            "only the tool point for 'global-clip' (the thesis's technique); "
            "use method='global-optimize' to keep other points clear",
        )
    radius = max(p.radius for p in points)
    reference = Clipped(thesis_reference(path, hold), walls, clearance=margin + radius)
    t = _grid(reference.duration, dt)
    targets, _, _ = reference.sample_many(t)
    q = _initial_configurations(robot, targets, branch, q_start, reference)
    v, a = central_differences(q, dt)
    traj = JointTrajectory(t, q, v, a)
    clearance = trajectory_clearance(robot, traj, walls, points)
    return Plan(traj, "global-clip", margin, time.perf_counter() - started, 0, clearance, "solved")


# ----------------------------------------------------------------------- global-optimize
class _SequentialQP:
    """The sparse SQP of ``"global-optimize"``, in step-scaled variables.

    Variables per tick k = 0..K: ``q_k``, ``u_k = v_k dt`` and (k < K) ``w_k = a_k dt^2``, all in
    rad, so the double-integrator rows ``q_{k+1} = q_k + u_k + w_k / 2``, ``u_{k+1} = u_k + w_k``
    have unit coefficients and OSQP sees a well-scaled problem.
    """

    def __init__(self, robot, path, walls, points, dt, hold, branch, q_start, margin, settings):
        if robot.nq != robot.nv:
            raise InvalidParameter(
                "robot",
                robot.name,
                "an arm with nq == nv for 'global-optimize' (no continuous "
                "joints stored as cos/sin)",
            )
        self.robot, self.path, self.walls, self.dt, self.hold = robot, path, walls, dt, hold
        self.margin, self.s = margin, settings
        self.points = PointSet(robot, points)
        self.tool = PointSet(robot, None)
        self.n = robot.nv
        self.t = _grid(path.duration, dt)
        self.K = len(self.t) - 1
        self.ref, _, _ = path.sample_many(self.t)
        clear = Clipped(path, walls, clearance=margin + max(self.points.radii.max(), 0.0))
        targets, _, _ = clear.sample_many(self.t)
        self.q_guess = _initial_configurations(robot, targets, branch, q_start, clear)

    # index helpers ------------------------------------------------------------------
    def _layout(self):
        n, K = self.n, self.K
        self.iq = lambda k: k * n
        self.iu = lambda k: (K + 1) * n + k * n
        self.iw = lambda k: 2 * (K + 1) * n + k * n
        self.nx = (3 * K + 2) * n

    def _build_structure(self):
        """Constant sparsity of P and A, with index maps for in-place value updates."""
        n, K = self.n, self.K
        m_pts, m_walls = len(self.points), len(self.walls)
        rows, cols, vals = [], [], []
        r = 0
        # Double-integrator equalities: q_{k+1} - q_k - u_k - w_k/2 = 0 ; u_{k+1} - u_k - w_k = 0
        for k in range(K):
            for i in range(n):
                rows += [r] * 4
                cols += [self.iq(k + 1) + i, self.iq(k) + i, self.iu(k) + i, self.iw(k) + i]
                vals += [1.0, -1.0, -1.0, -0.5]
                r += 1
            for i in range(n):
                rows += [r] * 3
                cols += [self.iu(k + 1) + i, self.iu(k) + i, self.iw(k) + i]
                vals += [1.0, -1.0, -1.0]
                r += 1
        self.n_dyn = r
        for i in range(n):  # at rest at the start of the motion
            rows.append(r)
            cols.append(self.iu(0) + i)
            vals.append(1.0)
            r += 1
        self.n_eq = r
        for k in range(K + 1):  # joint position limits
            for i in range(n):
                rows.append(r)
                cols.append(self.iq(k) + i)
                vals.append(1.0)
                r += 1
        self.row_wall_knot = r
        self.coef_start = len(vals)
        # Wall rows at the knots: g^T q_k >= ...
        for k in range(K + 1):
            for _ in range(m_pts * m_walls):
                rows += [r] * n
                cols += [self.iq(k) + i for i in range(n)]
                vals += [1.0] * n
                r += 1
        self.row_wall_mid = r
        # Wall rows at mid-interval: g^T (q_k + u_k/2 + w_k/8) >= ...
        for k in range(K):
            for _ in range(m_pts * m_walls):
                for base in (self.iq(k), self.iu(k), self.iw(k)):
                    rows += [r] * n
                    cols += [base + i for i in range(n)]
                    vals += [1.0] * n
                r += 1
        self.n_wall_rows = r - self.row_wall_knot
        self.n_core, self.m_core = self.nx, r
        self.n_core_entries = len(vals)
        # Elastic mode: each wall row j also gets a slack s_j >= 0 with an exact L1 penalty,
        # so a linearisation that cannot be met (a zero distance gradient, a far guess) still
        # gives a step; the clearance check on the real model decides success. It is solved
        # only when the plain QP is infeasible: the penalty slows OSQP down.
        e_rows, e_cols = list(rows), list(cols)
        for j in range(self.n_wall_rows):
            e_rows += [self.row_wall_knot + j, r + j]
            e_cols += [self.n_core + j, self.n_core + j]
        self.a_vals = np.array(vals)
        # P: tracking (J^T J on q_k blocks, upper triangle), proximal, acceleration
        prow, pcol = [], []
        for k in range(K + 1):
            for i in range(n):
                for j in range(i, n):
                    prow.append(self.iq(k) + i)
                    pcol.append(self.iq(k) + j)
        for k in range(K):
            for i in range(n):
                prow.append(self.iw(k) + i)
                pcol.append(self.iw(k) + i)
        for k in range(K + 1):  # keep every u in P's structure (tiny weight) for OSQP's scaling
            for i in range(n):
                prow.append(self.iu(k) + i)
                pcol.append(self.iu(k) + i)
        self.triu = np.triu_indices(n)
        ones = np.ones(len(prow))
        nx_e, m_e = self.n_core + self.n_wall_rows, r + self.n_wall_rows
        self.qp = {}
        for mode, (ar, ac, shape_a, nx) in {
            "plain": (rows, cols, (r, self.n_core), self.n_core),
            "elastic": (e_rows, e_cols, (m_e, nx_e), nx_e),
        }.items():
            A, a_perm = csc_with_map(ar, ac, np.ones(len(ar)), shape_a)
            P, p_perm = csc_with_map(prow, pcol, ones, (nx, nx))
            self.qp[mode] = {
                "P": P,
                "A": A,
                "a_perm": a_perm,
                "p_perm": p_perm,
                "nx": nx,
                "solver": None,
            }

    def _linearise(self, qbar: np.ndarray):
        """Tool and point kinematics at every knot and mid-interval of the current iterate."""
        K, n = self.K, self.n
        tool_p = np.zeros((K + 1, 3))
        tool_J = np.zeros((K + 1, 3, n))
        m = len(self.points)
        pts_p = np.zeros((K + 1, m, 3))
        pts_J = np.zeros((K + 1, m, 3, n))
        for k in range(K + 1):
            p, J = self.tool.compute(qbar[k])
            tool_p[k], tool_J[k] = p[0], J[0]
            p, J = self.points.compute(qbar[k])
            pts_p[k], pts_J[k] = p, J
        return tool_p, tool_J, pts_p, pts_J

    def _mid(self, x: np.ndarray) -> np.ndarray:
        n, K = self.n, self.K
        q = x[: (K + 1) * n].reshape(K + 1, n)
        u = x[(K + 1) * n : 2 * (K + 1) * n].reshape(K + 1, n)
        w = x[2 * (K + 1) * n : self.n_core].reshape(K, n)
        return q[:-1] + 0.5 * u[:-1] + 0.125 * w  # the parabola at mid-interval

    def _wall_rows(self, pts_p, pts_J):
        """Coefficients g (rows, n) and lower bounds of the linearised wall rows."""
        normals = np.array([w.normal for w in self.walls]).reshape(-1, 3)  # (nw, 3)
        offsets = np.array([w.offset for w in self.walls]).reshape(-1)
        # g[k, i, j] = n_j^T J_ki : (N, m, nw, n)
        g = np.einsum("wc,kmcn->kmwn", normals, pts_J)
        dist = np.einsum("wc,kmc->kmw", normals, pts_p) - offsets - self.points.radii[:, None]
        return g, dist

    def _split(self, x: np.ndarray):
        n, K = self.n, self.K
        q = x[: (K + 1) * n].reshape(K + 1, n)
        w = x[2 * (K + 1) * n : self.n_core].reshape(K, n)
        return q, w  # positions and scaled accelerations

    def _merit(self, x: np.ndarray) -> tuple[float, float]:
        """The nonlinear merit of ``x`` and its worst wall violation.

        The merit is the objective plus the L1 penalty on violations of ``margin`` at the
        knots and mid-intervals; the violation is in m.
        """
        q, w = self._split(x)
        qmid = self._mid(x)
        err = np.array([self.tool.positions_at(qk)[0] for qk in q]) - self.ref
        cost = self.wp * float(np.sum(err**2)) + self.ww * float(np.sum(w**2))
        cost += self.wpost * float(np.sum((q - self.posture) ** 2))
        if not self.walls:
            return cost, 0.0
        viol = 0.0
        worst = 0.0
        for qs in (q, qmid):
            for qk in qs:
                d = wall_distances(self.points.positions_at(qk), self.points.radii, self.walls)
                short = np.maximum(0.0, self.margin - d)
                viol += float(short.sum())
                worst = max(worst, float(short.max()))
        return cost + self.s.slack_penalty * self.dt * viol, worst

    def _solve(self, mode: str, Px, c, Ax, l_vec, u_vec, x0):
        """Solve the plain or elastic QP with its own persistent OSQP workspace."""
        qp = self.qp[mode]
        n_w = self.n_wall_rows
        if mode == "elastic":
            Ax = np.concatenate([Ax[: self.n_core_entries], np.ones(2 * n_w)])[qp["a_perm"]]
            c = np.concatenate([c, np.full(n_w, self.s.slack_penalty * self.dt)])
            l_vec = np.concatenate([l_vec, np.zeros(n_w)])
            u_vec = np.concatenate([u_vec, np.full(n_w, np.inf)])
            x0 = np.concatenate([x0, np.zeros(n_w)])
        else:
            Ax = Ax[qp["a_perm"]]
        Px = Px[qp["p_perm"]]
        if qp["solver"] is None:
            P, A = qp["P"], qp["A"]
            P.data, A.data = Px, Ax
            qp["solver"] = osqp.OSQP()
            qp["solver"].setup(
                P,
                c,
                A,
                l_vec,
                u_vec,
                verbose=False,
                eps_abs=self.s.eps,
                eps_rel=self.s.eps,
                max_iter=20000,
                polishing=True,
                warm_starting=True,
                adaptive_rho=True,
            )
        else:
            qp["solver"].update(q=c, l=l_vec, u=u_vec, Px=Px, Ax=Ax)
        qp["solver"].warm_start(x=x0)
        res = qp["solver"].solve(raise_error=False)
        raise_if_interrupted(res.info.status_val)  # Ctrl-C during the solve: OSQP caught it
        solved = res.info.status_val in (
            osqp.SolverStatus.OSQP_SOLVED,
            osqp.SolverStatus.OSQP_SOLVED_INACCURATE,
        )
        x = None
        if solved and res.x is not None and np.all(np.isfinite(res.x)):
            x = np.array(res.x[: self.n_core])
        info = {
            "mode": mode,
            "osqp_status": res.info.status,
            "osqp_iterations": int(res.info.iter),
            "solve_time": float(res.info.solve_time),
        }
        return x, info

    def run(self, started: float) -> Plan:
        """Run the sequential QP with a Levenberg-Marquardt proximal term.

        A step that does not lower the nonlinear merit (objective plus L1 penalty on wall
        violations) is rejected and retried with a stiffer proximal weight; an accepted one
        relaxes it. A linearisation the plain QP cannot meet is solved in elastic mode.
        """
        s, n, K, dt = self.s, self.n, self.K, self.dt
        self._layout()
        self._build_structure()
        robot = self.robot
        self.wp = dt / s.position_scale**2
        self.ww = dt / (s.acceleration_scale * dt * dt) ** 2  # w = a dt^2
        self.wpost = dt / s.posture_scale**2
        self.posture = self.q_guess.copy()
        mu = 1.0 / s.step_scale**2  # proximal weight per tick, adapted
        mu_min, mu_max = 1e-3 * mu, 1e8 * mu
        lower = np.tile(robot.lower_position_limit, K + 1)
        upper = np.tile(robot.upper_position_limit, K + 1)
        n_w = self.n_wall_rows

        qbar = self.q_guess.copy()
        x = np.zeros(self.n_core)
        x[: (K + 1) * n] = qbar.ravel()
        v0, a0 = central_differences(qbar, dt)  # a start for u and w
        v0[0] = 0.0
        x[(K + 1) * n : 2 * (K + 1) * n] = (v0 * dt).ravel()
        x[2 * (K + 1) * n :] = (a0[:-1] * dt * dt).ravel()
        merit, worst = np.inf, np.inf  # the guess is no consistent double integrator
        last_step = np.inf
        history: list[dict] = []
        status = "max_iterations"
        for _ in range(s.max_iterations):
            qmid = self._mid(x)
            tool_p, tool_J, pts_p, pts_J = self._linearise(qbar)
            mid_pts_p = np.zeros((K, len(self.points), 3))
            mid_pts_J = np.zeros((K, len(self.points), 3, n))
            for k in range(K):
                p, J = self.points.compute(qmid[k])
                mid_pts_p[k], mid_pts_J[k] = p, J
            # ---- constraints, linearised at the iterate
            g, dist = self._wall_rows(pts_p, pts_J)
            gm, distm = self._wall_rows(mid_pts_p, mid_pts_J)
            lb_knot = (self.margin - (dist - np.einsum("kmwn,kn->kmw", g, qbar))).ravel()
            lb_mid = (self.margin - (distm - np.einsum("kmwn,kn->kmw", gm, qmid))).ravel()
            coef = self.a_vals.copy()
            nk = g.size
            coef[self.coef_start : self.coef_start + nk] = g.ravel()
            gm3 = np.concatenate([gm, 0.5 * gm, 0.125 * gm], axis=-1)  # q, u, w blocks
            coef[self.coef_start + nk : self.coef_start + nk + gm3.size] = gm3.ravel()
            l_vec = np.concatenate([np.zeros(self.n_eq), lower, lb_knot, lb_mid])
            u_vec = np.concatenate([np.zeros(self.n_eq), upper, np.full(n_w, np.inf)])
            # ---- cost (Gauss-Newton on the tool error), the proximal term added per attempt
            JtJ = np.einsum("kci,kcj->kij", tool_J, tool_J)  # (K+1, n, n)
            b = tool_p - np.einsum("kci,ki->kc", tool_J, qbar) - self.ref
            base_P = 2.0 * self.wp * JtJ + 2.0 * self.wpost * np.eye(n)[None]
            base_c = (
                2.0 * self.wp * np.einsum("kci,kc->ki", tool_J, b) - 2.0 * self.wpost * self.posture
            )
            accepted = False
            for _attempt in range(8):
                Pq = base_P + 2.0 * mu * np.eye(n)[None]
                p_vals = np.concatenate(
                    [
                        Pq[:, self.triu[0], self.triu[1]].ravel(),
                        np.full(K * n, 2.0 * self.ww),
                        np.full((K + 1) * n, 1e-12),
                    ]
                )
                c = np.zeros(self.n_core)
                c[: (K + 1) * n] = (base_c - 2.0 * mu * qbar).ravel()
                x_new, info = self._solve("plain", p_vals, c, coef, l_vec, u_vec, x)
                if x_new is None:
                    history.append(info | {"accepted": False, "proximal": mu})
                    x_new, info = self._solve("elastic", p_vals, c, coef, l_vec, u_vec, x)
                if x_new is None:
                    history.append(info | {"accepted": False, "proximal": mu})
                    mu = min(10.0 * mu, mu_max)
                    continue
                new_merit, new_worst = self._merit(x_new)
                q_new, _ = self._split(x_new)
                step = float(np.max(np.abs(q_new - qbar)))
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
                    x, qbar, last_step = x_new, q_new.copy(), step
                    merit, worst = new_merit, new_worst
                    mu = max(mu / 3.0, mu_min)
                    accepted = True
                    break
                mu = min(10.0 * mu, mu_max)
            if not accepted:
                status = "no step lowers the merit"
                break
            if worst <= s.violation_tol and last_step <= s.step_tol:
                status = "solved"
                break
        traj = self._trajectory(x)
        clearance = trajectory_clearance(
            robot, traj, self.walls, self.points.points, s.check_factor
        )
        if clearance < 0.0:
            raise PlanningError("global-optimize", status, clearance, history)
        if status != "solved" and clearance >= self.margin - s.violation_tol:
            status = "solved"  # clear by the margin; only the step tolerance was not met
        elif status != "solved":
            short = 1e3 * (self.margin - clearance)
            status = f"{status}; clear, {short:.3g} mm short of the margin"
        full = self._with_hold(traj)
        iterations = sum(1 for h in history if h.get("accepted"))
        return Plan(
            full,
            "global-optimize",
            self.margin,
            time.perf_counter() - started,
            iterations,
            clearance,
            status,
            history,
        )

    def _trajectory(self, x: np.ndarray) -> JointTrajectory:
        n, K, dt = self.n, self.K, self.dt
        q = x[: (K + 1) * n].reshape(K + 1, n)
        v = x[(K + 1) * n : 2 * (K + 1) * n].reshape(K + 1, n) / dt
        a = np.zeros((K + 1, n))
        a[:K] = x[2 * (K + 1) * n : self.n_core].reshape(K, n) / (dt * dt)
        return JointTrajectory(self.t + self.hold, q.copy(), v.copy(), a)

    def _with_hold(self, traj: JointTrajectory) -> JointTrajectory:
        steps = round(self.hold / self.dt)
        if steps == 0:
            return traj
        t = np.arange(steps) * self.dt
        q = np.repeat(traj.q[:1], steps, axis=0)
        zero = np.zeros((steps, self.n))
        return JointTrajectory(t, q, zero, zero.copy()).then(traj)
