"""Long runs: 100,000 ticks of each on-line controller, memory measured, no growth allowed.

LocalAvoidance plans in the loop's call here (``planner="inline"``), so its plans and their
book-keeping are in the process measured.

The planar arm runs the Fig 4.7 circle across its wall over and over (127 loops, the wall rows
switching on and off every loop) with its own integrator (ABA, semi-implicit Euler at 1 ms: no
recording, so what grows would be the controller's). The resident set size (RSS, from
/proc/self/statm) is read after 10,000 ticks (warm) and at the end; tracemalloc is not used
here, it would slow the look-ahead form 15 times (tests/test_reliability.py runs 10,000 ticks of
each, with tracemalloc for the single-step form and RSS for the look-ahead one).

Run: .venv/bin/python benchmarks/long_run.py  (writes results/long_run.md; ~6 minutes)
"""

from __future__ import annotations

import os
import time

import numpy as np
import pinocchio as pin
from common import write

import robots
from avoidance.paths import Sequence
from controllers import LocalAvoidance, SingleStepAvoidance, scenarios
from controllers.experiments.runner import start_configuration
from controllers.online.horizon.qp import HorizonAvoidance

TICKS, WARM = 100_000, 10_000


def _rss() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def main() -> None:
    robot = robots.load("planar_2link")
    sc = scenarios.get("fig4_7")
    loops = Sequence([sc.path] * (TICKS // 780 + 2))
    rows = []
    for form in (SingleStepAvoidance, LocalAvoidance, HorizonAvoidance):
        ctl = form(robot, obstacles=sc.walls, kp=95.0, reference=loops)
        model, data = robot.model, robot.model.createData()
        q, v = start_configuration(robot, sc), np.zeros(2)
        dt = 1e-3
        worst, fallbacks, started = np.inf, 0, time.perf_counter()
        for k in range(TICKS):
            tau = ctl(k * dt, q, v)
            v = v + dt * pin.aba(model, data, q, v, tau)
            q = pin.integrate(model, q, dt * v)
            worst = min(worst, ctl.diagnostics["min_distance"])
            fallbacks += ctl.diagnostics["status"] != 0
            if k == WARM:
                warm = _rss()
        end = _rss()
        elapsed = time.perf_counter() - started
        rows.append(
            f"| {form.__name__} | {TICKS} | {warm / 2**20:.1f} | {end / 2**20:.1f} | "
            f"**{(end - warm) / 1e6:+.3f}** | {max(0.0, -worst) * 1e3:.3f} | {fallbacks} "
            f"| {elapsed:.0f} |"
        )
        print(rows[-1], flush=True)
    body = "\n".join(
        [
            "| controller | ticks | RSS after 10,000 ticks (MiB) | RSS at the end (MiB) | "
            "growth (MB) | worst penetration (mm) | fallback ticks | wall time (s) |",
            "|---|---|---|---|---|---|---|---|",
            *rows,
        ]
    )
    write("long_run", "100,000 ticks: memory and behaviour", body)


if __name__ == "__main__":
    main()
