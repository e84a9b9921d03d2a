"""meshcat playback per arm: the self-contained page's size, its build time, its load time.

For each arm, one recorded run (the thesis arms' Fig 4.7 and Fig 4.12 local runs, the Panda's
panda_wall, a UR5 swing under computed torque): the time to build the scene and its animation
(median of 5), the size of ``playback.html``, and the time headless Chromium takes from opening
the file to a rendered frame (median of 3; SwiftShader WebGL on the CPU). It also renders the
README's screenshots of the thesis arms (docs/figures/playback_<scenario>.png) at the first
moment a wall row binds, so the halo is in the picture.

Run: .venv/bin/python benchmarks/playback.py  (writes results/playback.md; needs Chromium)
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
from common import median, repeat, write

import robots
from controllers import Playback, run, simulate
from controllers.viz.snapshot import snapshot

FIGURES = Path(__file__).resolve().parent.parent / "docs" / "figures"


def _swing(robot: robots.Robot, duration: float = 3.0):
    q0 = robot.neutral()
    amp = 0.5 * np.ones(robot.nv)

    def policy(t, q, v):
        qd = q0 + amp * np.sin(2.0 * t)
        vd, ad = 2.0 * amp * np.cos(2.0 * t), -4.0 * amp * np.sin(2.0 * t)
        return robot.inverse_dynamics(q, v, ad + 100.0 * (qd - q) + 20.0 * (vd - v))

    return simulate(robot, policy, duration=duration, dt=1e-3, q0=q0)


def _first_binding(pb: Playback) -> float:
    state = pb.result.diagnostics.get("pair_state")
    if state is None:
        return 0.0
    binding = np.flatnonzero(state[pb.frame_ticks].max(axis=1) == 2)
    return float(pb.frame_times[binding[0]]) + 0.5 / pb.fps if binding.size else 0.0


def main() -> None:
    cases = [
        ("planar_2link", "fig4_7", lambda: run("fig4_7")),
        ("crs_3dof", "fig4_12", lambda: run("fig4_12")),
        ("ur5", "UR5 swing, 3 s", lambda: _swing(robots.load("ur5"))),
        ("panda", "panda_wall", lambda: run("panda_wall")),
    ]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for arm, label, record in cases:
            result = record()
            robot = robots.load(arm)
            build = repeat(lambda result=result, robot=robot: Playback(result, robot=robot), 5)
            pb = Playback(result, robot=robot)
            page = pb.save_html(Path(tmp) / f"{arm}.html")
            loads = []
            for _ in range(3):
                started = time.perf_counter()
                snapshot(page, Path(tmp) / f"{arm}.png")
                loads.append(time.perf_counter() - started)
            if arm in ("planar_2link", "crs_3dof"):
                snapshot(page, FIGURES / f"playback_{label}.png", at=_first_binding(pb))
            rows.append(
                f"| {arm} | {label} | {pb.duration:.2f} | {len(pb.frame_ticks)} | "
                f"{len(robot.visual_model.geometryObjects)} | "
                f"{page.stat().st_size / 1e6:.2f} | {median(build) * 1e3:.0f} | "
                f"{median(loads):.1f} |"
            )
            print(rows[-1], flush=True)
    body = "\n".join(
        [
            "| arm | recording | animation (s) | keyframes (30 fps) | visual nodes | "
            "playback.html (MB) | build, median of 5 (ms) | Chromium open to rendered, "
            "median of 3 (s) |",
            "|---|---|---|---|---|---|---|---|",
            *rows,
            "",
            "The page inlines meshcat's viewer (0.85 MB of JavaScript) and the robot's meshes; the "
            "animation itself is small (position and rotation per visual node per keyframe). "
            "Chromium's time includes its start (one fresh headless browser per load).",
        ]
    )
    write("playback", "meshcat playback: page size, build and load time per arm", body)


if __name__ == "__main__":
    main()
