"""Adversarial searches of the on-line forms, per arm and plant: issue 33's counts.

For each cell (``fig4_7`` planar, ``fig4_12`` CRS, ``panda_wall`` Panda), each on-line form
(``local``, ``reactive``) and each plant (``exact``; ``mismatch``: +20 % mass, 0.5 N m s/rad,
the state a tick late, the gate told ``stop_model_error = 0.2``), :func:`falsify` runs a CMA-ES
search of ``--budget`` cases (``controllers/experiments/falsify.py``: starts anywhere inside the
joint limits, velocities up to 0.8 of the limits, a wall 0-20 mm past where a plain brake comes
closest, a reference through it). It reports the viable cases (the plain brake keeps clear),
those that went in by more than 0.05 mm, and the smallest clearance of any viable case. The
searches run two at a time (the machine's two cores); the figures do not depend on the machine.

Run: .venv/bin/python benchmarks/falsify.py [--budget 500] [--plants exact,mismatch]
(writes results/falsify.md; every search's log under out/falsify-bench/)
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from concurrent.futures import ProcessPoolExecutor

from common import write

CELLS = {"fig4_7": "planar_2link", "fig4_12": "crs_3dof", "panda_wall": "panda"}
FORMS = ("local", "reactive")


def _one(job: tuple[str, str, str, int, int]) -> dict:
    from controllers import LocalSettings, ReactiveSettings
    from controllers.experiments.falsify import falsify
    from controllers.scenarios.registry import get

    cell, form, plant, budget, seed = job
    sc = get(cell)
    if plant == "mismatch":  # the gate counts on a plant up to 20 % heavier
        kind = LocalSettings if form == "local" else ReactiveSettings
        sc = dataclasses.replace(sc, settings=kind(stop_model_error=0.2))
    started = time.perf_counter()
    out = f"out/falsify-bench/{cell}-{form}-{plant}"
    result = falsify(
        sc, form, budget=budget, seed=seed, out=out, plant=None if plant == "exact" else plant
    )
    viable = [r for r in result.rows if r["viable"]]
    worst = min((r["min_clearance"] for r in viable), default=float("nan"))
    return dict(
        cell=cell,
        arm=CELLS[cell],
        form=form,
        plant=plant,
        cases=len(result.rows),
        viable=len(viable),
        went_in=len(result.penetrating),
        worst=worst,
        seconds=time.perf_counter() - started,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--budget", type=int, default=500, help="cases per search (500)")
    parser.add_argument("--plants", default="exact,mismatch", help="exact,mismatch")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    jobs = [
        (c, f, p, args.budget, args.seed)
        for p in args.plants.split(",")
        for c in CELLS
        for f in FORMS
    ]
    with ProcessPoolExecutor(max_workers=2) as pool:
        rows = list(pool.map(_one, jobs))
    lines = [
        f"CMA-ES searches of {args.budget} cases each (seed {args.seed}), run two at a time.",
        "A case is viable when the plain brake from its start, on its plant, keeps clear;",
        "'in' counts the viable cases whose run went more than 0.05 mm into an obstacle.",
        "",
        "| cell | arm | form | plant | cases | viable | in | smallest clearance (mm) | s |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['cell']} | {r['arm']} | {r['form']} | {r['plant']} | {r['cases']} | "
            f"{r['viable']} | {r['went_in']} | {r['worst'] * 1e3:.3f} | {r['seconds']:.0f} |"
        )
    write("falsify", "Adversarial searches of the on-line forms (issue 33)", "\n".join(lines))


if __name__ == "__main__":
    main()
