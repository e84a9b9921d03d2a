"""Record the on-line QPs of armguard 0.1 (commit cdf77e7) on recorded states: the golden data.

This is how tests/data/golden_qp.npz was made, kept for its provenance; it reads 0.1's private
solver attributes, so it runs against that commit only:
``git worktree add /tmp/v01 cdf77e7 && PYTHONPATH=/tmp/v01 python tests/golden/record_at_0_1.py
tests/data/golden_qp.npz``. tests/test_golden_qp.py replays the ticks on today's controllers.

For every thesis scenario and panda_wall, both on-line forms run the scenario as controllers.run
does; at a dozen chosen ticks (approach, the switch to the Cartesian task, ticks with distance
rows on, fallback ticks, free ticks) the data handed to OSQP (scaled P, q, A, l, u), the
controller's memory before the tick (local: previous plan, its time, the applied acceleration)
and the tick's inputs and torque are kept.
"""

from __future__ import annotations

import sys

import numpy as np

import robots
from controllers import LocalAvoidance, SingleStepAvoidance, scenarios
from controllers.experiments.runner import start_configuration
from controllers.simulation import simulate

SCENARIOS = (
    "fig4_5",
    "fig4_6",
    "fig4_7",
    "fig4_8",
    "fig4_12",
    "panda_wall",
    "crs_redundant",
    "moving_wall",
    "sphere_obstacle",
)
FORMS = ("local", "single-step")


class _Spy:
    def __init__(self, inner, sink):
        self._inner, self._sink = inner, sink

    def __getattr__(self, name):
        attr = getattr(self._inner, name)
        if name in ("update", "update_data_vec", "update_data_mat"):

            def wrapped(*args, **kwargs):
                self._sink[name] = (
                    [np.array(a) if a is not None else None for a in args],
                    {k: np.array(v) for k, v in kwargs.items()},
                )
                return attr(*args, **kwargs)

            return wrapped
        return attr


def build(form, sc, robot):
    reference = sc.reference()
    if form == "local":
        return LocalAvoidance(
            robot,
            obstacles=sc.walls,
            points=sc.points,
            kp=sc.kp,
            kv=sc.kv,
            dt=sc.dt,
            reference=reference,
            task_axes=sc.task_axes,
            settings=sc.settings,
        )
    return SingleStepAvoidance(
        robot,
        obstacles=sc.walls,
        points=sc.points,
        kp=sc.kp,
        kv=sc.kv,
        dt=sc.dt,
        reference=reference,
        task_axes=sc.task_axes,
    )


def run_pass(form, sc, robot, keep=None):
    ctl = build(form, sc, robot)
    q_start = start_configuration(robot, sc)
    approach = 0.5 * sc.hold
    sink = {}
    if form == "local":
        ctl._solver = _Spy(ctl._solver, sink)
    else:
        ctl._ext = _Spy(ctl._ext, sink)
    log, kept = [], {}
    k = [0]

    def policy(t, q, v):
        i = k[0]
        k[0] += 1
        joint = t < approach
        pre = None
        if form == "local":
            pre = (
                None if ctl._x_prev is None else ctl._x_prev.copy(),
                ctl._t_prev,
                None if ctl._a_applied is None else ctl._a_applied.copy(),
            )
        if joint:
            tau = ctl.torque(q, v, t=t, q_ref=q_start, check=False)
        else:
            tau = ctl.torque(q, v, t=t, check=False)
        d = ctl.diagnostics
        log.append((d["rows_on"], d["fallback"], joint))
        if keep is not None and i in keep:
            kept[i] = {
                "t": t,
                "q": q.copy(),
                "v": v.copy(),
                "joint": joint,
                "pre": pre,
                "tau": tau.copy(),
                "fallback": d["fallback"],
                "sink": {n: v for n, v in sink.items()},
            }
        return tau

    simulate(robot, policy, duration=sc.duration, dt=sc.dt, q0=sc.q0)
    return ctl, log, kept


def choose(log, dt, hold):
    n = len(log)
    approach_end = next(i for i, (_, _, j) in enumerate(log) if not j)
    picks = {1, approach_end - 1, approach_end, approach_end + 1}
    on = [i for i, (r, _, j) in enumerate(log) if r > 0 and not j]
    picks |= {on[int(x)] for x in np.linspace(0, len(on) - 1, 5)} if on else set()
    bad = [i for i, (_, f, _) in enumerate(log) if f != "qp"]
    picks |= set(bad[:2])
    free = [i for i, (r, _, j) in enumerate(log) if r == 0 and not j]
    picks |= {free[int(x)] for x in np.linspace(0, len(free) - 1, 2)} if free else set()
    return sorted(p for p in picks if 0 <= p < n)


def main(out):
    arrays = {}
    for name in SCENARIOS:
        sc = scenarios.get(name)
        robot = robots.load(sc.robot)
        for form in FORMS:
            _, log, _ = run_pass(form, sc, robot)
            picks = choose(log, sc.dt, sc.hold)
            ctl, _, kept = run_pass(form, sc, robot, set(picks))
            key = f"{name}/{form}"
            if form == "local":
                arrays[f"{key}/P_rows"] = ctl._P_rows[ctl._p_perm]
                arrays[f"{key}/P_cols"] = ctl._P_cols[ctl._p_perm]
                arrays[f"{key}/A_rows"] = ctl._A_rows[ctl._a_perm]
                arrays[f"{key}/A_cols"] = ctl._A_cols[ctl._a_perm]
                arrays[f"{key}/shape"] = np.array([ctl.n_rows, ctl.nx])
            else:
                n, Pn = ctl.n, ctl.n_pairs
                arrays[f"{key}/P_rows"] = ctl._iu.copy()
                arrays[f"{key}/P_cols"] = ctl._ju.copy()
                rows = np.concatenate([np.r_[np.arange(Pn + n), Pn + n + j] for j in range(n)])
                cols = np.repeat(np.arange(n), Pn + n + 1)
                arrays[f"{key}/A_rows"], arrays[f"{key}/A_cols"] = rows, cols
                arrays[f"{key}/shape"] = np.array([ctl.n_rows, n])
            arrays[f"{key}/ticks"] = np.array(sorted(kept))
            for i, rec in kept.items():
                base = f"{key}/{i}"
                arrays[f"{base}/t"] = np.array(rec["t"])
                arrays[f"{base}/q"], arrays[f"{base}/v"] = rec["q"], rec["v"]
                arrays[f"{base}/joint"] = np.array(rec["joint"])
                arrays[f"{base}/tau"] = rec["tau"]
                arrays[f"{base}/fallback"] = np.array(rec["fallback"])
                if form == "local":
                    x_prev, t_prev, a_applied = rec["pre"]
                    if x_prev is not None:
                        arrays[f"{base}/x_prev"] = x_prev
                        arrays[f"{base}/t_prev"] = np.array(t_prev)
                    if a_applied is not None:
                        arrays[f"{base}/a_applied"] = a_applied
                    _, kw = rec["sink"]["update"]
                    for f in ("q", "l", "u", "Px", "Ax"):
                        arrays[f"{base}/qp_{f}"] = kw[f]
                else:
                    (qv, lo, hi), _ = rec["sink"]["update_data_vec"]
                    (px, _, ax, _), _ = rec["sink"]["update_data_mat"]
                    arrays[f"{base}/qp_q"], arrays[f"{base}/qp_l"], arrays[f"{base}/qp_u"] = (
                        qv,
                        lo,
                        hi,
                    )
                    arrays[f"{base}/qp_Px"], arrays[f"{base}/qp_Ax"] = px, ax
            print(
                key, "ticks", sorted(kept), [kept[i]["fallback"] for i in sorted(kept)], flush=True
            )
    np.savez_compressed(out, **arrays)


if __name__ == "__main__":
    main(sys.argv[1])
