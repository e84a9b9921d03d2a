"""armguard against its peers on the same task, the same robot, in one process.

The task (benchmarks/common.py): the Panda's tool follows a circle that crosses a wall (half of
it behind the wall), a posture term keeps the arm near its start, three points (the tool,
link4, link6, with radii 0, 6, 6 cm) must stay clear of the wall; 1 ms steps, two loops.

- armguard ``SingleStepAvoidance`` (acceleration level, one persistent OSQP workspace), its
  controller tick alone (no plant), replayed on its own recorded closed loop; and the same with
  the fourth point (link5: 4 wall rows), as in benchmarks/tick.py; and with a safety distance
  above the margin pink's barriers keep (the same margin or more, at armguard's speed).
- pink (``pin-pink``): ``solve_ik`` with a ``FrameTask`` (position only), a ``PostureTask`` and,
  for the barrier cases, one ``PositionBarrier`` per point on the wall's axis, then
  ``Configuration.integrate_inplace``: its step (velocity level, kinematic), with its fastest
  solver (daqp) and with osqp (armguard's solver), with and without the barriers.
- qpsolvers backends on armguard's own QP (200 snapshots of the single-step QP taken along the
  run): osqp re-created per call (as qpsolvers does), proxqp, daqp and quadprog against the
  persistent OSQP workspace, with each one's distance to the exact solution (quadprog's, an
  active-set dual method; cross-checked against proxqp at 1e-12) and its worst row violation.

Behaviour beside speed, so that speed is never bought with safety: the minimum wall margin of
the three points over the run (m; negative = inside) and the tool's RMS error to the reference.
armguard's behaviour is its closed loop on the Pinocchio plant (RK4, torques limited); pink's is
its own kinematic integration (it has no dynamics). Timings are medians over every step, the
cases interleaved in blocks of 250 steps.

Run: .venv/bin/python benchmarks/peers.py  (writes results/peers.md; needs the bench extra)
"""

from __future__ import annotations

import logging
import time

import numpy as np
import pinocchio as pin
from common import Replay, interleave, median, percentile, record, wall_case, write

from avoidance import PointSet
from controllers import SingleStepAvoidance, SingleStepSettings

WARMUP, BLOCK = 300, 250
PINK_POINTS = ("panda_hand_tcp", "panda_link4", "panda_link6")
POSTURE_COST = 1e-3
SAFETY = 0.03  # m: a safety distance above the margin pink's barriers keep


def _armguard(robot, points, wall, q0, safety: float = 0.0):
    settings = SingleStepSettings(posture_gain=10.0, safety_distance=safety)
    return SingleStepAvoidance(
        robot, obstacles=[wall], points=points, kp=100.0, posture=q0, settings=settings
    )


class _Pink:
    """pink's differential IK loop on the same task: one step = solve_ik + integrate."""

    def __init__(self, robot, path, wall, q0, points, *, barriers: bool, solver: str, steps: int):
        import pink
        from pink.barriers import PositionBarrier
        from pink.tasks import FrameTask, PostureTask

        self.robot, self.path, self.solver = robot, path, solver
        self.config = pink.Configuration(robot.model, robot.model.createData(), q0.copy())
        self.frame = FrameTask(robot.ee_frame, position_cost=1.0, orientation_cost=0.0)
        self.frame.set_target_from_configuration(self.config)
        posture = PostureTask(cost=POSTURE_COST)
        posture.set_target(q0)
        self.tasks = [self.frame, posture]
        # the wall: free side normal . p >= offset; pink bounds one axis of a frame's position
        axis = int(np.argmax(np.abs(wall.normal)))
        sign = np.sign(wall.normal[axis])
        self.barriers = []
        if barriers:
            for p in points:
                # n_a x_a >= offset + r: x_a >= offset + r (n_a = 1) or x_a <= -(offset + r)
                limit = np.array([sign * (wall.offset + p.radius)])
                kw = {"p_min": limit} if sign > 0 else {"p_max": limit}
                self.barriers.append(PositionBarrier(p.frame, indices=[axis], **kw))
        self.k, self.t, self.times, self.q, self.failures = 0, 0.0, [], [q0.copy()], 0
        self.pose = pin.SE3.Identity()
        self.steps = steps

    @property
    def done(self) -> bool:
        return self.k >= self.steps

    def block(self, n: int) -> None:
        import pink

        dt = 1e-3
        for _ in range(n):
            self.pose.translation = self.path.sample(self.t)[0]
            started = time.perf_counter()
            self.frame.set_target(self.pose)
            try:
                v = pink.solve_ik(
                    self.config,
                    self.tasks,
                    dt,
                    solver=self.solver,
                    barriers=self.barriers,
                    safety_break=False,
                )
            except pink.exceptions.NoSolutionFound:
                v = np.zeros(self.robot.nv)  # pink found no step: hold still, counted
                self.failures += 1
            self.config.integrate_inplace(v, dt)
            elapsed = time.perf_counter() - started
            if self.k >= WARMUP:
                self.times.append(elapsed)
            self.q.append(self.config.q.copy())
            self.k += 1
            self.t = (self.t + dt) % self.path.duration


def _failed(case) -> int:
    """Steps without a regular solution: pink's NoSolutionFound, armguard's fallbacks."""
    if isinstance(case, _Pink):
        return case.failures
    return case.c.failures["relaxed"] + case.c.failures["brake"]


def _behaviour(robot, qs, times, path, wall, points) -> tuple[float, float]:
    pts = PointSet(robot, points)
    margin, err = np.inf, []
    for q, t in zip(qs, times, strict=True):
        P = pts.positions_at(q)
        margin = min(margin, float(np.min(P @ wall.normal - wall.offset - pts.radii)))
        err.append(np.linalg.norm(P[0] - path.sample(t)[0]))
    return margin, float(np.sqrt(np.mean(np.square(err))))


def main() -> None:
    import qpsolvers

    logging.getLogger().setLevel(logging.ERROR)  # pink logs every joint-limit excursion
    robot, points4, wall, path, q0 = wall_case("panda")
    points3 = [p for p in points4 if p.frame in PINK_POINTS]
    duration = 2 * path.duration
    # armguard: its closed loop (behaviour), then replays of it (timing)
    ours = {  # name: (points, safety distance)
        "armguard SingleStepAvoidance, 3 wall rows": (points3, 0.0),
        "armguard SingleStepAvoidance, 4 wall rows": (points4, 0.0),
        f"armguard SingleStepAvoidance, 3 wall rows, {SAFETY * 1e3:.0f} mm safety distance": (
            points3,
            SAFETY,
        ),
    }
    recordings = {
        name: record(robot, _armguard(robot, pts, wall, q0, safety), path, q0, duration)
        for name, (pts, safety) in ours.items()
    }
    steps = WARMUP + len(next(iter(recordings.values())))
    pink = {
        (b, solver): _Pink(robot, path, wall, q0, points3, barriers=b, solver=solver, steps=steps)
        for b in (False, True)
        for solver in ("daqp", "osqp")
    }
    cases = {
        **{
            name: Replay(_armguard(robot, pts, wall, q0, safety), recordings[name], warmup=WARMUP)
            for name, (pts, safety) in ours.items()
        },
        **{
            f"pink, {'3 barriers' if b else 'no barrier'}, {solver}": case
            for (b, solver), case in pink.items()
        },
    }
    rec3 = recordings["armguard SingleStepAvoidance, 3 wall rows"]  # pink's step count
    interleave(cases, BLOCK)
    us = 1e6
    base = median(cases["armguard SingleStepAvoidance, 3 wall rows"].times)
    lines = [
        "| controller | step median (us) | p99 (us) | step / armguard's (3 rows) | "
        "min wall margin (mm) | tool RMS error (mm) | failed steps |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, c in cases.items():
        if isinstance(c, Replay):
            rec, pts = recordings[name], points3  # the margin of pink's three points
            qs, ts = [r[1] for r in rec], [r[0] for r in rec]
        else:
            pts, qs = points3, c.q[: len(rec3)]
            ts = [(k * 1e-3) % path.duration for k in range(len(qs))]
        margin, rms = _behaviour(robot, qs, ts, path, wall, pts)
        ratio = median(c.times) / base
        lines.append(
            f"| {name} | **{median(c.times) * us:.0f}** | "
            f"{percentile(c.times, 99) * us:.0f} | {ratio:.1f}x | {margin * 1e3:.2f} | "
            f"{rms * 1e3:.2f} | {_failed(c)} |"
        )
    # qpsolvers backends on armguard's own QP
    snap_ctl = _armguard(robot, points4, wall, q0)
    snaps = _capture(snap_ctl, recordings["armguard SingleStepAvoidance, 4 wall rows"])
    backends = ["osqp", "proxqp", "daqp", "quadprog"]
    qp_lines = [
        "| backend | solve median (us) | / persistent OSQP | distance to the exact "
        "solution (max) | worst row violation |",
        "|---|---|---|---|---|",
    ]
    exact = [qpsolvers.solve_qp(*_ineq(s), solver="quadprog") for s in snaps]
    check = [
        qpsolvers.solve_qp(*_ineq(s), solver="proxqp", eps_abs=1e-12, eps_rel=0) for s in snaps
    ]
    cross = max(float(np.max(np.abs(a - b))) for a, b in zip(exact, check, strict=True))
    persistent = _persistent_osqp(snaps, exact)
    times = {b: [] for b in backends}
    dist = dict.fromkeys(backends, 0.0)
    viol = dict.fromkeys(backends, 0.0)
    for _ in range(3):  # interleaved rounds
        for b in backends:
            for s, x_exact in zip(snaps, exact, strict=True):
                args = _ineq(s)
                started = time.perf_counter()
                x = qpsolvers.solve_qp(*args, solver=b)
                times[b].append(time.perf_counter() - started)
                dist[b] = max(dist[b], float(np.max(np.abs(x - x_exact))))
                viol[b] = max(viol[b], _violation(s, x))
    p_time = median(persistent["times"])
    qp_lines.append(
        f"| armguard's persistent OSQP workspace (update + warm-started solve, "
        f"C level) | **{p_time * us:.1f}** | 1.0x | {persistent['dist']:.1e} | "
        f"{persistent['viol']:.1e} |"
    )
    for b in backends:
        qp_lines.append(
            f"| qpsolvers {b}{' (re-created per call)' if b == 'osqp' else ''} | "
            f"{median(times[b]) * us:.1f} | {median(times[b]) / p_time:.1f}x | "
            f"{dist[b]:.1e} | {viol[b]:.1e} |"
        )
    body = "\n".join(
        [
            "## The same task, side by side (Panda, 1 ms steps)",
            "",
            *lines,
            "",
            "armguard's step is its controller tick (torque from the state); pink's is `solve_ik` "
            "plus `integrate_inplace` (its forward kinematics). Behaviour: armguard in its "
            "closed loop on the Pinocchio plant with the Panda's torque limits; pink on its own "
            "kinematic integration. The safety-distance case keeps every point at least "
            f"{SAFETY * 1e3:.0f} mm from the wall, more than pink's barriers keep: the same margin "
            "or more, at armguard's speed.",
            "",
            f"## qpsolvers backends on armguard's own QP ({len(snaps)} snapshots, 7 variables, "
            f"{snaps[0][2].shape[0]} rows)",
            "",
            *qp_lines,
            "",
            f"The exact solution: quadprog's (proxqp at eps 1e-12 agrees to {cross:.1e}). "
            "Distances in rad/s^2, violations in the rows' units (m/s^2, N m).",
        ]
    )
    write("peers", "armguard and its peers on one task", body)


def _capture(controller, ticks, count: int = 200):
    """(P, q, A, l, u) of the controller's QP at ``count`` ticks spread over ``ticks``: its
    assembly's data as the tick handed it to OSQP."""
    out = []
    keep = set(np.linspace(WARMUP, len(ticks) - 1, count).astype(int).tolist())
    asm = controller.assembly
    for k, (t, q, v, x, xd, xdd) in enumerate(ticks):
        controller.torque(q, v, x, xd, xdd, t=t, check=False)
        if k in keep:
            P = asm.P.toarray()
            P = P + np.triu(P, 1).T
            out.append((P, asm.linear.copy(), asm.A.toarray(), asm.lower.copy(), asm.upper.copy()))
    return out


def _ineq(snapshot):
    """qpsolvers' form: G x <= h from l <= A x <= u, finite bounds only."""
    P, q, A, lower, upper = snapshot
    lo, hi = lower > -1e20, upper < 1e20
    G = np.vstack([A[hi], -A[lo]])
    h = np.concatenate([upper[hi], -lower[lo]])
    return P, q, G, h


def _violation(snapshot, x) -> float:
    _, _, A, lower, upper = snapshot
    Ax = A @ x
    return float(max(np.max(lower - Ax), np.max(Ax - upper), 0.0))


def _persistent_osqp(snaps, exact):
    """One OSQP workspace solving the snapshots in order, updated in place (as the tick does:
    the C solver's update_data_vec / update_data_mat, its own warm start)."""
    import osqp
    from scipy import sparse

    P0, q0, A0, l0, u0 = snaps[0]
    upper = np.triu(np.ones_like(P0)).T > 0  # column-major order of P's upper triangle
    Pi = sparse.csc_matrix(np.triu(np.ones_like(P0)))
    Pi.data = np.triu(P0).T[upper]
    Ai = sparse.csc_matrix(np.ones_like(A0))
    Ai.data = A0.T.ravel()
    solver = osqp.OSQP()
    solver.setup(
        Pi,
        q0,
        Ai,
        np.maximum(l0, -1e30),
        np.minimum(u0, 1e30),
        verbose=False,
        eps_abs=1e-6,
        eps_rel=1e-6,
        polishing=False,
        warm_starting=True,
    )
    ext = solver._solver
    data = [
        (q, np.maximum(lo, -1e30), np.minimum(hi, 1e30), np.triu(P).T[upper], A.T.ravel())
        for P, q, A, lo, hi in snaps
    ]
    times, dist, viol = [], 0.0, 0.0
    for _ in range(3):
        for (q, lo, hi, Px, Ax), s, x_exact in zip(data, snaps, exact, strict=True):
            started = time.perf_counter()
            ext.update_data_vec(q=q, l=lo, u=hi)
            ext.update_data_mat(P_x=Px, P_i=None, A_x=Ax, A_i=None)
            ext.solve()
            times.append(time.perf_counter() - started)
            x = np.array(ext.solution.x)
            dist = max(dist, float(np.max(np.abs(x - x_exact))))
            viol = max(viol, _violation(s, x))
    return {"times": times, "dist": dist, "viol": viol}


if __name__ == "__main__":
    main()
