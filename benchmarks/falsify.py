"""Adversarial searches of the on-line forms, per arm and plant: issue 33's counts.

For each cell (``fig4_7`` planar, ``fig4_12`` CRS, ``panda_wall`` Panda), each on-line form
(``local``, ``single-step``) and each plant (``exact``; ``mujoco``, MuJoCo's dynamics of the same
URDF; ``mismatch``: +20 % mass, 0.5 N m s/rad,
the state a tick late, the controller told :data:`MISMATCH_GATE`), :func:`falsify` runs CMA-ES
searches of ``--budget`` cases, one per seed of ``--seeds`` (fresh searches spread wider than
one long one, which settles on one region) (``controllers/experiments/falsify.py``: starts
anywhere inside the joint limits, velocities up to 0.8 of the limits, a wall 0-20 mm past
where a plain brake comes closest, a reference through it). It reports the viable cases (the
plain brake keeps clear), those among them that started near-stretched or near-folded
(``|sin q_elbow| < 0.1``), those that went in by more than 0.05 mm, and the smallest
clearance of any viable case. The searches run two at a time (the machine's two cores); the
figures do not depend on the machine.

Run: .venv/bin/python benchmarks/falsify.py [--budget 500 | fig4_7=460,fig4_12=1400,panda_wall=100]
[--seeds 0,1] [--plants exact,mismatch] [--append: keep the rows this run does not redo]
[--cells fig4_7,fig4_12,panda_table] [--forms local,single-step] [--workers 2] (writes
results/falsify.md;
every search's log under out/falsify-bench/)
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor, as_completed

import numpy as np
from common import RESULTS, write

CELLS = {"fig4_7": "planar_2link", "fig4_12": "crs_3dof", "panda_wall": "panda"}
#: Cells whose shapes are the URDF's convex hulls (``--cells panda_table``): on the exact plant.
GEOMETRY_CELLS = {"panda_table": "panda", "panda_shelf": "panda"}
ELBOW = {"planar_2link": 1, "crs_3dof": 2, "panda": 3}  # the joint that stretches the arm
FORMS = ("local", "single-step")
PLANTS = ("exact", "mismatch", "mujoco")
PENETRATION = 5e-5  # m: 'went in'
#: The settings on the mismatched plant: a stop counts on a plant 20 % heavier and keeps 40 % of
#: the torque limits for the feedback that holds a heavier arm on it; the tick is told the state
#: is a tick late (it brings it forward, and the observer pairs each velocity change with the
#: torque that made it), and the observer, paired right, runs at 600 rad/s (150 lags a stop).
MISMATCH_GATE = {
    "stop_model_error": 0.2,
    "stop_torque_share": 0.6,
    "state_delay": 1,
    "disturbance_bandwidth": 600.0,
}


def _one(job: tuple[str, str, str, int, int]) -> dict:
    from controllers import LocalSettings, SingleStepSettings
    from controllers.experiments.falsify import falsify
    from controllers.scenarios.registry import get

    cell, form, plant, budget, seed = job
    sc = get(cell)
    if plant == "mismatch":  # the gate counts on a plant up to 20 % heavier
        kind = LocalSettings if form == "local" else SingleStepSettings
        own = dataclasses.asdict(sc.settings) if sc.settings is not None else {}
        sc = dataclasses.replace(sc, settings=kind(**{**own, **MISMATCH_GATE}))
    started = time.perf_counter()
    out = f"out/falsify-bench/{cell}-{form}-{plant}-{seed}"
    result = falsify(
        sc, form, budget=budget, seed=seed, out=out, plant=None if plant == "exact" else plant
    )
    viable = [r for r in result.rows if r["viable"]]
    elbow = ELBOW[{**CELLS, **GEOMETRY_CELLS}[cell]]
    singular = sum(abs(np.sin(r["q0"][elbow])) < 0.1 for r in viable)
    return dict(
        key=(cell, form, plant),
        cases=len(result.rows),
        viable=len(viable),
        singular=int(singular),
        went_in=sum(r["max_penetration"] > PENETRATION for r in viable),
        worst=min((r["min_clearance"] for r in viable), default=float("nan")),
        seconds=time.perf_counter() - started,
    )


def _pooled(runs: list[dict]) -> dict:
    """One row of the table: the searches of one cell, form and plant added up."""
    return dict(
        cases=sum(r["cases"] for r in runs),
        viable=sum(r["viable"] for r in runs),
        singular=sum(r["singular"] for r in runs),
        went_in=sum(r["went_in"] for r in runs),
        worst=min(r["worst"] for r in runs),
        seconds=sum(r["seconds"] for r in runs),
        searches=len(runs),
    )


def _budgets(text: str, cells: list[str]) -> dict[str, int]:
    """Cases per search of each cell: ``"500"`` for all, or ``"fig4_7=400,panda_wall=100"``."""
    if "=" not in text:
        return dict.fromkeys(cells, int(text))
    given = dict(item.split("=") for item in text.split(","))
    return {c: int(given[c]) for c in cells}


def _said(budget: dict[str, int]) -> str:
    """The budgets as the table's text says them."""
    if len(set(budget.values())) == 1:
        return str(next(iter(budget.values())))
    return ", ".join(f"{n} ({c})" for c, n in budget.items())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--budget", default="500", help="cases per search: 500, or per cell: fig4_7=400,..."
    )
    parser.add_argument("--seeds", default="0", help="one search per seed (0)")
    parser.add_argument("--plants", default="exact,mismatch", help="exact,mismatch,mujoco")
    parser.add_argument("--cells", default=",".join(CELLS), help="fig4_7,fig4_12,panda_wall")
    parser.add_argument("--forms", default=",".join(FORMS), help="local,single-step")
    parser.add_argument("--workers", type=int, default=2, help="searches at a time (2)")
    parser.add_argument(
        "--append", action="store_true", help="keep the rows of results/falsify.md this run has not"
    )
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    budget = _budgets(args.budget, args.cells.split(","))
    jobs = [
        (c, f, p, budget[c], seed)
        for p in args.plants.split(",")
        for c in args.cells.split(",")
        for f in args.forms.split(",")
        for seed in seeds
    ]
    jobs.sort(key=lambda j: j[0] == "panda_wall")  # the long ones last
    kept = _kept({(c, f, p) for c, f, p, _, _ in jobs}) if args.append else ([], [])
    started, runs = time.perf_counter(), []
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        for done in as_completed([pool.submit(_one, job) for job in jobs]):
            runs.append(done.result())  # the table so far, rewritten as each search ends
            wall = time.perf_counter() - started
            run = _run_line(args, budget, len(runs), len(jobs), wall)
            _write([*kept[0], run], [*kept[1], *_rows(runs)])


_RUN = "- run: "  # a run's line in the results, kept by --append


def _run_line(args, budget: dict[str, int], done: int, searches: int, wall: float) -> str:
    """What one run of this script did, as its line in the results."""
    so_far = "" if done == searches else f", {done} of {searches} searches done"
    return (
        f"{_RUN}plants {args.plants}, cells {args.cells}, forms {args.forms}: searches of "
        f"{_said(budget)} cases, seeds {args.seeds}, the gate on the mismatched plant "
        f"{MISMATCH_GATE}, "
        f"{wall / 60:.0f} min{so_far}"
    )


def _kept(keys: set[tuple[str, str, str]]) -> tuple[list[str], list[str]]:
    """The run lines and table rows of ``results/falsify.md`` that this run does not redo.

    ``keys``: the run's ``(cell, form, plant)``.
    """
    path = RESULTS / "falsify.md"
    if not path.exists():
        return [], []
    lines = path.read_text().splitlines()
    runs = [x for x in lines if x.startswith(_RUN)]
    rows = [x for x in lines if x.startswith("| ") and x.count("|") == 12]
    rows = [x for x in rows if x.split("|")[4].strip() in PLANTS]

    def key(row: str) -> tuple[str, str, str]:
        cell, _, form, plant = (c.strip() for c in row.split("|")[1:5])
        return cell, form, plant

    return runs, [x for x in rows if key(x) not in keys]


def _rows(runs: list[dict]) -> list[str]:
    """The table's rows of these searches, one per cell, form and plant."""
    grouped = defaultdict(list)
    for r in runs:
        grouped[r["key"]].append(r)
    out = []
    for (cell, form, plant), group in sorted(grouped.items()):
        r = _pooled(group)
        out.append(
            f"| {cell} | {CELLS[cell]} | {form} | {plant} | {r['searches']} | {r['cases']} | "
            f"{r['viable']} | {r['singular']} | {r['went_in']} | {r['worst'] * 1e3:.3f} | "
            f"{r['seconds']:.0f} |"
        )
    return out


def _write(run_lines: list[str], rows: list[str]) -> None:
    """``results/falsify.md`` from the runs' lines and the table's rows."""
    lines = [
        "CMA-ES searches, one or two at a time on the machine's two cores; test runs shared it",
        "now and then (they slow a search, not its figures). A case is viable when the witness",
        "brake from its start, on its plant, keeps clear and comes to rest (the plain brake;",
        "on the other plants the plain brake with the on-line forms' disturbance observer,",
        "as the plain one sinks on the heavier one). 'near-singular' counts the viable starts with",
        "|sin q_elbow| < 0.1 (near-stretched or near-folded); 'in' counts the viable cases",
        "whose run went more than 0.05 mm into an obstacle. The mismatched plant: +20 % mass",
        "and inertia, 0.5 N m s/rad viscous friction, the state a tick late; the controller",
        "told the settings its run's line gives (the last mismatched run's: the delay, a stop",
        "counting on a plant 20 % heavier with 0.6 of the torque limits, the observer at 600);",
        "MuJoCo's plant: the same URDF's dynamics, the controller on its defaults.",
        "",
        *run_lines,
        "",
        "| cell | arm | form | plant | searches | cases | viable | near-singular | in "
        "| smallest clearance (mm) | core-s |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
        *sorted(rows, key=lambda x: [x.split("|")[i] for i in (4, 1, 3)]),
    ]
    write("falsify", "Adversarial searches of the on-line forms (issue 33)", "\n".join(lines))


if __name__ == "__main__":
    main()
