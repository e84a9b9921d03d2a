"""How the tick grows: with the number of (point, obstacle) rows, with the number of joints; and
the global planner's time against the length of its horizon.

1. Rows: ``SingleStepAvoidance`` on the Panda's circle across a wall (benchmarks/common.py), with
   1 checked point (the tool) and 1..64 walls, and with 4 points and 1..16 walls (4..64 rows).
   The extra walls stand around the workspace at 0.05..0.3 m from the tool's circle, so some of
   their rows switch on. The marginal cost of a row is the slope of a least-squares line
   through the medians.
2. Joints: the same controller, tool point and one wall, on planar_2link (2), crs_3dof (3),
   ur5 (6) and panda (7).
3. Global planner: ``avoidance.plan`` on the planar arm's Fig 4.7 circle with 1/2 to 4 loops
   (the horizon: 785 to 6,284 samples at 1 ms), ``global-clip`` and ``global-optimize``.
4. Collision pairs: what a near and a far pair of the Panda's collision geometry cost against
   boxes, capsules and convex meshes, as hulls (coal) and as capsules (compiled), the slope of
   the call's median against the pair count (``benchmarks/collision.py``'s measurement).

Every case is recorded once in closed loop and replayed by fresh controllers, interleaved in
blocks of 200 ticks; 300 warm-up ticks are not counted. Medians of the per-tick wall time.

Run: .venv/bin/python benchmarks/scaling.py  (writes results/scaling.md)
"""

from __future__ import annotations

import numpy as np
from collision import per_pair_lines
from common import Replay, interleave, median, record, repeat, wall_case, write

from avoidance import Circle, Point, PointSet, Wall, plan
from controllers import SingleStepAvoidance, scenarios

WARMUP, BLOCK = 300, 200


def _walls(
    first: Wall, count: int, positions: np.ndarray, radii: np.ndarray, rng: np.random.Generator
) -> list[Wall]:
    """``first`` and ``count - 1`` random walls that every checked point clears by 5-30 cm over
    the whole recorded motion (``positions``: (ticks, points, 3)), so the rows switch on and
    off and the problem stays feasible."""
    walls = [first]
    for i in range(count - 1):
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        closest = float(np.min(positions @ normal - radii))
        walls.append(Wall(normal, closest - rng.uniform(0.05, 0.3), name=f"extra {i}"))
    return walls


def _case(robot, points, walls, ticks) -> Replay:
    controller = SingleStepAvoidance(robot, obstacles=walls, points=points, kp=100.0)
    return Replay(controller, ticks, warmup=WARMUP, count=3000)


def _slope(rows: list[int], times: list[float]) -> tuple[float, float]:
    A = np.column_stack([rows, np.ones(len(rows))])
    (slope, intercept), *_ = np.linalg.lstsq(A, np.asarray(times), rcond=None)
    return float(slope), float(intercept)


def main() -> None:
    us = 1e6
    rng = np.random.default_rng(7)
    robot, points4, wall, path, q0 = wall_case("panda")
    ticks = record(
        robot, SingleStepAvoidance(robot, obstacles=[wall], points=points4, kp=100.0), path, q0
    )
    pts = PointSet(robot, points4)
    positions = np.array([pts.positions_at(q) for _, q, *_ in ticks])
    many = _walls(wall, 64, positions, pts.radii, rng)
    tool = [Point("panda_hand_tcp")]
    cases = {}
    for w in (1, 2, 4, 8, 16, 32, 64):
        cases[("1 point", w)] = _case(robot, tool, many[:w], ticks)
    for w in (1, 2, 4, 8, 16):
        cases[("4 points", w)] = _case(robot, points4, many[:w], ticks)
    interleave(cases, BLOCK)
    rows_lines = [
        "| points | walls | rows | rows on (mean) | fallback ticks | tick median (us) |",
        "|---|---|---|---|---|---|",
    ]
    fits = {}
    for label in ("1 point", "4 points"):
        xs, ys = [], []
        for (lab, w), c in cases.items():
            if lab != label:
                continue
            med = median(c.times) * us
            fallbacks = c.c.failures["relaxed"] + c.c.failures["brake"]
            rows = c.c.n_pairs
            rows_lines.append(
                f"| {label} | {w} | {rows} | {np.mean(c.rows_on):.1f} | {fallbacks} | {med:.1f} |"
            )
            xs.append(rows)
            ys.append(med)
        fits[label] = _slope(xs, ys)
    # joints
    joint_cases = {}
    for arm in ("planar_2link", "crs_3dof", "ur5", "panda"):
        r, pts, w, p, q = wall_case(arm)
        t = record(r, SingleStepAvoidance(r, obstacles=[w], points=pts[:1], kp=100.0), p, q)
        joint_cases[arm] = _case(r, pts[:1], [w], t)
    interleave(joint_cases, BLOCK)
    joint_lines = ["| arm | joints | tick median (us) |", "|---|---|---|"]
    for arm, c in joint_cases.items():
        joint_lines.append(f"| {arm} | {c.c.n} | {median(c.times) * us:.1f} |")
    # the global planner against its horizon
    sc = scenarios.get("fig4_7")
    planar = wall_case("planar_2link")[0]
    circle = sc.path
    plan_lines = [
        "| loops | samples (1 ms) | global-clip (s, median of 3) | "
        "global-optimize (s, median of 3) | optimize / clip |",
        "|---|---|---|---|---|",
    ]
    for turns in (0.5, 1.0, 2.0, 4.0):
        path = Circle(circle.center, circle.radius, circle.omega, turns=turns)
        samples = round(path.duration / 1e-3) + 1
        times = {}
        for method in ("global-clip", "global-optimize"):
            times[method] = median(
                repeat(lambda m=method, p=path: plan(planar, p, sc.walls, method=m, dt=1e-3), 3)
            )
        plan_lines.append(
            f"| {turns:g} | {samples} | {times['global-clip']:.3f} | "
            f"{times['global-optimize']:.3f} | "
            f"{times['global-optimize'] / times['global-clip']:.1f} |"
        )
    body = "\n".join(
        [
            "## Tick against the number of (point, obstacle) rows (SingleStepAvoidance, Panda)",
            "",
            *rows_lines,
            "",
            *(
                f"- {label}: **{slope:.2f} us per row** (least squares over the medians; "
                f"{intercept:.1f} us at zero rows)"
                for label, (slope, intercept) in fits.items()
            ),
            "",
            "A row's own arithmetic (its distance terms, its bound, its column of the constraint "
            "matrix) is compiled (controllers/online/single_step/kernels.py); what a row adds "
            "beyond it is "
            "OSQP's work on a larger KKT system.",
            "",
            "## Tick against the number of joints (tool point, one wall)",
            "",
            *joint_lines,
            "",
            "## The global planner against its horizon (planar arm, Fig 4.7's circle and wall)",
            "",
            *plan_lines,
            "",
            "## A collision pair's cost (Panda, one state; benchmarks/collision.py)",
            "",
            *per_pair_lines(robot, q0),
        ]
    )
    write("scaling", "How the tick and the planner grow", body)


if __name__ == "__main__":
    main()
