"""What the robot's collision geometry costs (``avoidance.collision``; issue 18's first step).

1. Per pair: :meth:`CollisionPairs.terms` on the Panda at a fixed state against 1..8 obstacles
   of one kind (boxes, capsules, convex meshes), all near (coal called for every pair) or all
   far (the bounding balls only); the robot side is the link hulls (7 hulls, built from the
   URDF's meshes and finger boxes) or each URDF geometry (16: meshes and boxes). The cost of a
   pair is the slope of a least-squares line through the medians against the pair count.
   Also the bodies as capsules (``CapsulePairs``, 10 moving capsules).
2. The tick: ``SingleStepAvoidance`` on the Panda with the three checked points and four walls of
   ``benchmarks/common.py`` (today's tick), against the same controller with ``points=[]`` and
   ``geometry="collision"`` (hulls) or ``geometry="capsules"``, a table and a box on it and
   self-collision, each replaying its own recorded closed loop, interleaved in blocks of 200
   ticks; medians and their ratio.

Run: .venv/bin/python benchmarks/collision.py  (writes results/collision.md)
"""

from __future__ import annotations

import time

import numpy as np
from common import Replay, interleave, median, record, wall_case, write

from avoidance import Box, Capsule, ConvexMesh, Line, Wall
from avoidance.collision import CapsulePairs, CollisionPairs
from controllers import SingleStepAvoidance

US = 1e6


def _obstacles(kind: str, count: int, far: bool) -> list:
    """``count`` obstacles of ``kind`` 5 cm under the Panda's hand (near) or 3 m off (far)."""
    rng = np.random.default_rng(1)
    out = []
    for i in range(count):
        c = np.array([0.45, 0.0, 0.25]) + rng.normal(scale=0.05, size=3)
        c = c + (np.array([3.0, 0.0, 0.0]) if far else 0.0)
        if kind == "box":
            out.append(Box(c, (0.1, 0.1, 0.02), name=f"box {i}"))
        elif kind == "capsule":
            out.append(Capsule(c - (0.1, 0, 0), c + np.array([0.1, 0, 0]), 0.03, name=f"cap {i}"))
        else:
            out.append(ConvexMesh(rng.normal(scale=0.04, size=(20, 3)) + c, name=f"mesh {i}"))
    return out


def _time(pairs, q: np.ndarray, v: np.ndarray, n: int = 300) -> float:
    """The median time (s) of what the tick calls: ``terms`` (hulls), ``fill`` (capsules)."""
    if isinstance(pairs, CapsulePairs):
        P, nv = pairs.count, len(v)
        out = (np.empty(P), np.empty((P, nv)), np.empty(P), np.empty(P))

        def call():
            pairs.fill(q, v, 0.0, None, *out)
    else:

        def call():
            pairs.terms(q, v)

    for _ in range(30):
        call()
    times = []
    for _ in range(n):
        started = time.perf_counter()
        call()
        times.append(time.perf_counter() - started)
    return median(times)


def per_pair_lines(robot, q: np.ndarray) -> list[str]:
    v = np.full(robot.nv, 0.1)
    lines = [
        "| robot side | obstacles | pairs | near (s = far) | median per call (us) | "
        "per pair (us) |",
        "|---|---|---|---|---|---|",
    ]
    sides = (("hulls", "link hulls (7)"), ("each", "URDF geometries (16)"))
    sides += (("capsules", "body capsules (10)"),)
    for form, side in sides:
        for kind in ("box", "capsule", "mesh"):
            for far in (False, True):
                counts, medians = [], []
                for n in (1, 2, 4, 8):
                    obstacles = _obstacles(kind, n, far)
                    reach = 100.0 if not far else 0.15
                    if form == "capsules":
                        pairs = CapsulePairs(robot, obstacles, reach=reach)
                    else:
                        pairs = CollisionPairs(
                            robot, obstacles, reach=reach, per_link=form == "hulls"
                        )
                    counts.append(pairs.count)
                    medians.append(_time(pairs, q, v) * US)
                slope = np.polyfit(counts, medians, 1)[0]
                lines.append(
                    f"| {side} | {kind} | {counts[0]}..{counts[-1]} | {'far' if far else 'near'} "
                    f"| {medians[0]:.0f}..{medians[-1]:.0f} | {slope:.2f} |"
                )
    return lines


def tick_lines() -> list[str]:
    robot, points, wall, path, q0 = wall_case("panda")
    walls = [
        wall,
        Wall((0.0, 0.0, 1.0), -0.05, name="floor"),
        Wall((0.0, 1.0, 0.0), -0.6, name="side y = -0.6"),
        Wall((0.0, -1.0, 0.0), -0.6, name="side y = 0.6"),
    ]
    today = SingleStepAvoidance(robot, obstacles=walls, points=points, kp=100.0)
    ticks_today = record(robot, today, path, q0)
    x0 = robot.ee_position(q0)
    table = Box(x0 + np.array([0.1, 0.0, -0.35]), (0.3, 0.4, 0.02), name="table")
    box = Box(x0 + np.array([0.25, 0.0, -0.28]), (0.05, 0.05, 0.05), name="box")
    reach = Line(x0, x0 + np.array([0.15, 0.0, -0.2]), 2.0)
    geometry = dict(geometry="collision", self_collision=True)
    cell = SingleStepAvoidance(robot, obstacles=[table, box], points=[], kp=100.0, **geometry)
    ticks_cell = record(robot, cell, reach, q0, duration=3.0)
    cases = {
        "today: 3 points, 4 walls": Replay(
            SingleStepAvoidance(robot, obstacles=walls, points=points, kp=100.0), ticks_today
        ),
        "collision geometry: table, box, self-collision": Replay(
            SingleStepAvoidance(robot, obstacles=[table, box], points=[], kp=100.0, **geometry),
            ticks_cell,
        ),
    }
    capsules = dict(geometry="capsules", self_collision=True)
    fitted = SingleStepAvoidance(robot, obstacles=[table, box], points=[], kp=100.0, **capsules)
    ticks_capsules = record(robot, fitted, reach, q0, duration=3.0)
    cases["capsules: table, box, self-collision"] = Replay(
        SingleStepAvoidance(robot, obstacles=[table, box], points=[], kp=100.0, **capsules),
        ticks_capsules,
    )
    interleave(cases, 200)
    lines = ["| tick | rows | median (us) | / today |", "|---|---|---|---|"]
    base = median(next(iter(cases.values())).times)
    for label, c in cases.items():
        m = median(c.times)
        lines.append(f"| {label} | {c.c.n_pairs} | {m * US:.1f} | {m / base:.1f} |")
    lines += ["", f"The recorded runs' ticks per level: hulls {cell.failures}, capsules "]
    lines[-1] += f"{fitted.failures}."
    return lines


def main() -> None:
    robot, _, _, _, q0 = wall_case("panda")
    body = "\n".join(
        [
            "## Cost per pair (CollisionPairs.terms, CapsulePairs.fill; Panda, one state)",
            "",
            *per_pair_lines(robot, q0),
            "",
            "Hulls: near pairs call coal (GJK on the hulls, from Python: one call a pair); far "
            "pairs are the bounding balls' terms, vectorised. Capsules (`CapsulePairs.fill`, "
            "what the tick calls): every pair in one compiled call (closed forms, a bisection "
            "for boxes and cylinders), a convex mesh through coal; a far pair is one distance "
            "from the capsule's bounding ball.",
            "",
            "## The tick (SingleStepAvoidance, Panda)",
            "",
            *tick_lines(),
        ]
    )
    write("collision", "What the robot's collision geometry costs", body)


if __name__ == "__main__":
    main()
