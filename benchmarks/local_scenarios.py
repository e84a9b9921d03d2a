"""The local (on-line) layer on every local scenario: armguard's QP beside the thesis's law.

For each scenario: max penetration, max deviation from the wall-clipped path, RMS error and peak
torque on the path, solver fallbacks, median and p99 tick time and OSQP's own median solve time,
for ``local`` (LocalAvoidance at two rates, its planner in a worker process: the tick time is
the loop's own call, the plan's median time beside it), ``horizon`` (the same look-ahead QP
solved in every call, 0.1's ``local``) and ``single-step``; the thesis-style law at its 10 ms and
1 ms update steps on the thesis scenarios; side by side in one run. And for the redundant
scenarios, the clearance that the gradient-projection term gains at unchanged task error (the
same run with its weight set to 0), for both look-ahead forms.

Run: .venv/bin/python benchmarks/local_scenarios.py  (writes results/local_scenarios.md)
"""

from __future__ import annotations

import dataclasses

import numpy as np
from common import write

from controllers import LocalSettings, run, scenarios
from controllers.experiments.metrics import point_clearances

THESIS = ("fig4_7", "fig4_8", "fig4_12")
REDUNDANT = {"crs_redundant": 1, "panda_wall": 1}  # scenario: index of the point compared
MOVING = ("moving_wall", "sphere_obstacle")
ONLINE = ("local", "horizon", "single-step")


def _mm(x: float) -> str:
    return f"{x * 1e3:.3f}"


def main() -> None:
    rows = []
    header = (
        "| scenario | method | max penetration (mm) | max deviation (mm) | RMS (mm) | "
        "peak torque on the path (N m) | fallback ticks | tick median / p99 (ms) | "
        "OSQP solve median (ms) | plan median (ms) |\n|---|---|---|---|---|---|---|---|---|---|"
    )
    for name in THESIS + tuple(REDUNDANT) + MOVING:
        variants = [(m, {"planner": "worker"} if m == "local" else {}) for m in ONLINE]
        if name in THESIS:
            variants += [
                ("thesis-local", {"update_step": 0.01}),
                ("thesis-local", {"update_step": 0.001}),
            ]
        for method, kwargs in variants:
            m = run(name, method, **kwargs).metrics
            step = kwargs.get("update_step")
            label = method if step is None else f"{method} {step * 1e3:.0f} ms"
            plan = f"{m['median_plan_time'] * 1e3:.2f}" if "median_plan_time" in m else "-"
            if method in ONLINE:
                tick = f"{m['median_tick_time'] * 1e3:.2f} / {m['p99_tick_time'] * 1e3:.2f}"
                solve = f"{m['median_solve_time'] * 1e3:.3f}"
                fails = str(m["solver_failures"])
            else:
                tick = solve = fails = "-"
            rows.append(
                f"| {name} | {label} | {_mm(m['max_penetration'])} | "
                f"{_mm(m['max_deviation'])} | {_mm(m['rms_tracking_error'])} | "
                f"{m['peak_torque_path']:.1f} | {fails} | {tick} | {solve} | {plan} |"
            )
    gp = [
        "| scenario | method | point | min clearance without / with GP (mm) | task RMS "
        "without / with (mm) |\n|---|---|---|---|---|"
    ]
    for name, point in REDUNDANT.items():
        sc = scenarios.get(name)
        robot = sc.load_robot()
        base = sc.settings or LocalSettings()
        out = []
        for method, weight in [(m, w) for m in ("local", "horizon") for w in (0.0, 1.0)]:
            st = dataclasses.replace(base, nullspace_weight=weight * base.nullspace_weight)
            r = run(sc, method, settings=st)
            loop = r.t >= sc.hold
            c = point_clearances(robot, r.q[loop], sc.walls, sc.points)[:, point, 0]
            out.append((float(np.min(c)), r.metrics["rms_tracking_error"]))
        for i, method in enumerate(("local", "horizon")):
            off, on = out[2 * i], out[2 * i + 1]
            gp.append(
                f"| {name} | {method} | {sc.points[point].label} | {_mm(off[0])} / "
                f"{_mm(on[0])} | {_mm(off[1])} / {_mm(on[1])} |"
            )
    body = (
        header + "\n" + "\n".join(rows) + "\n\nGradient projection on the redundant "
        "scenarios (clearance of the point over the loop):\n\n" + "\n".join(gp) + "\n"
    )
    write("local_scenarios", "Local avoidance on the thesis and redundant scenarios", body)


if __name__ == "__main__":
    main()
