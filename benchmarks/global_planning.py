"""The cost of the global (off-line) layer on the thesis scenarios.

For Fig 4.5 (circle) and Fig 4.6 (diamond): planning time of "global-clip" and
"global-optimize", and the time to simulate and control the whole scenario at 1 kHz
(computed torque + RK4 on the ABA plant), medians over repeated runs, interleaved.
Also the global planner's time against the horizon length (circles of 1 to 8 loops).

Run: .venv/bin/python benchmarks/global_planning.py  (writes results/global_planning.md)
"""

from __future__ import annotations

import sys

from common import median, repeat, write

import robots
from avoidance import Circle, plan
from controllers import ComputedTorque, TrajectoryTracker, scenarios, simulate

REPEATS = int(sys.argv[1]) if len(sys.argv) > 1 else 5


def main() -> None:
    robot = robots.load("planar_2link")
    rows = []
    for name in ("fig4_5", "fig4_6"):
        sc = scenarios.get(name)
        times = {m: [] for m in ("global-clip", "global-optimize")}
        sim = []
        for _ in range(REPEATS):  # interleaved, so machine noise hits both alike
            for m in times:
                times[m] += repeat(
                    lambda m=m, s=sc: plan(robot, s.path, s.walls, method=m, hold=s.hold), 1
                )
            planned = plan(robot, sc.path, sc.walls, method="global-optimize", hold=sc.hold)
            tracker = TrajectoryTracker(
                ComputedTorque(robot, kp=sc.kp, kv=sc.kv), planned.trajectory
            )
            sim += repeat(lambda t=tracker, s=sc: simulate(robot, t, duration=s.duration), 1)
        clip, opt = median(times["global-clip"]), median(times["global-optimize"])
        rows.append(
            f"| {name} | {sc.duration:.3f} | {clip:.3f} | {opt:.3f} | {opt / clip:.2f} "
            f"| {median(sim):.3f} | {median(sim) / sc.duration:.3f} |"
        )
    body = [
        f"Medians of {REPEATS} interleaved runs, planar arm, dt = 1 ms.",
        "",
        "| scenario | motion (s) | global-clip plan (s) | global-optimize plan (s) | "
        "optimize / clip | simulate + control (s) | real-time factor |",
        "|---|---|---|---|---|---|---|",
        *rows,
        "",
        "global-optimize against the horizon: Fig 4.5 circle repeated for several loops "
        "(hold 0.2 s).",
        "",
        "| loops | knots | plan (s) | per knot (ms) |",
        "|---|---|---|---|",
    ]
    base = scenarios.PLANAR_CIRCLE
    wall = scenarios.get("fig4_5").walls
    for loops in (1, 2, 4, 8):
        path = Circle(base.center, base.radius, base.omega, turns=loops)
        t = median(repeat(lambda p=path: plan(robot, p, wall, hold=0.2), max(1, REPEATS // 2)))
        knots = round(path.duration / 1e-3) + 1
        body.append(f"| {loops} | {knots} | {t:.3f} | {1e3 * t / knots:.3f} |")
    write("global_planning", "Global planning and simulation cost", "\n".join(body))


if __name__ == "__main__":
    main()
