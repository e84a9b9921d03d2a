"""The look-ahead plan with and without the collision geometry, on the work cells.

``LocalAvoidance`` on every cell with collision geometry, the tick holding it as capsules; its
plan blind to the geometry (``plan_geometry_pairs=0``, the points only) and with the capsules'
nearest pair groups in its slots (the default, :mod:`controllers.online.horizon.geometry`). The
hulls (``geometry="collision"``) keep the blind plan: their row once, for reference. Reported:
the max deviation from the wall-clipped path, the URDF geometry's least distance beyond the
safety distance (from the recorded joint positions), the orientation error, fallback ticks and
the plan's median time.
The runs are simulated (the planner's latency modelled): every figure but the plan time is the
same on any machine.

Run: .venv/bin/python benchmarks/plan_geometry.py  (writes results/plan_geometry.md)
"""

from __future__ import annotations

import dataclasses

import numpy as np
from common import write

from controllers import LocalSettings, run, scenarios

CELLS = ("panda_table", "panda_shelf", "ur5_person", "panda_fold")
SLOTS = (0, LocalSettings().plan_geometry_pairs)


def _row(name: str, geometry: str, slots: int) -> str:
    sc = scenarios.get(name)
    sc = sc if geometry == "collision" else dataclasses.replace(sc, geometry=geometry)
    base = sc.settings_for(LocalSettings) or LocalSettings()
    m = run(sc, "local", settings=dataclasses.replace(base, plan_geometry_pairs=slots)).metrics
    turn = m.get("max_orientation_error")
    turn_text = "-" if turn is None else f"{np.degrees(turn):.2f}"
    fallbacks = int(m["ticks_relaxed"] + m["ticks_brake"])
    return (
        f"| {name} | {geometry} | {slots} | {m['max_deviation'] * 1e3:.2f} | "
        f"{m['min_geometry_clearance'] * 1e3:.3f} | {turn_text} | {fallbacks} | "
        f"{m['median_plan_time'] * 1e3:.2f} |"
    )


def main() -> None:
    rows = []
    for name in CELLS:
        for geometry, slots in (("collision", 0), *(("capsules", k) for k in SLOTS)):
            rows.append(_row(name, geometry, slots))
            print(rows[-1], flush=True)
    body = [
        "`LocalAvoidance` on the cells; `slots` 0: the plan sees the points only.",
        "",
        "| cell | tick's geometry | plan slots | max deviation (mm) | geometry clearance "
        "beyond the safety distance (mm) | orientation error (deg) | fallback ticks | "
        "plan median (ms) |",
        "|---|---|---|---|---|---|---|---|",
        *rows,
    ]
    write("plan_geometry", "The look-ahead plan and the collision geometry", "\n".join(body))


if __name__ == "__main__":
    main()
