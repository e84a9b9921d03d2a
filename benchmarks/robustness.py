"""The on-line controllers on plants that are not their model: scenario x plant x controller.

Plants (``controllers.plants``): ``exact`` (the controller's own model), ``mujoco`` (MuJoCo on
the same URDF: it must equal ``exact``), ``mismatch`` (every link's mass and rotational inertia
+20 %, 0.5 N m s/rad of viscous friction on every joint, the state one tick late) and, on the
Panda, ``payload`` (that and 0.5 kg at the tool). Controllers: ``local`` (LocalAvoidance),
``single-step`` (SingleStepAvoidance), each with its disturbance observer (the default, 150 rad/s)
and, on the mismatched plants, without it (``disturbance_bandwidth = 0``), to show what it
does. Every scenario of ``armguard list`` the on-line forms run (walls and spheres).

Reported per run: max penetration, max deviation from the wall-clipped reference, the ratio of
that deviation to the exact plant's and the issue's bound ``1.5 x exact + 1 mm``, fallback
ticks and the largest disturbance the observer estimated. Runs go two at a time (the machine's
two cores); the figures do not depend on the machine.

Run: .venv/bin/python benchmarks/robustness.py [--quick]   (writes results/robustness.md)
"""

from __future__ import annotations

import argparse
import importlib.util
from concurrent.futures import ProcessPoolExecutor

from common import write

from controllers import SingleStepSettings, scenarios

SCENARIOS = tuple(scenarios.names())  # every registered one: the thesis's and beyond
QUICK = ("fig4_7", "fig4_12", "panda_wall")
CONTROLLERS = ("local", "single-step")
ROBOT = {"fig4_12": "crs_3dof", "crs_redundant": "crs_3dof", "panda_wall": "panda"}


def _plants(name: str) -> list[str]:
    plants = ["exact", "mismatch"]
    if importlib.util.find_spec("mujoco") is not None:
        plants.insert(1, "mujoco")
    if ROBOT.get(name) == "panda":
        plants.append("payload")
    return plants


def _one(case: tuple[str, str, str, bool]) -> dict:
    """One run: ``(scenario, plant, method, observer on)`` to its figures."""
    from controllers import LocalSettings, SingleStepSettings, run

    name, plant, method, observer = case
    kind = LocalSettings if method == "local" else SingleStepSettings
    settings = None if observer else kind(disturbance_bandwidth=0.0)
    m = run(name, method, plant=plant, settings=settings).metrics
    return dict(
        scenario=name,
        plant=plant,
        method=method,
        observer=observer,
        penetration=m["max_penetration"],
        deviation=m["max_deviation"],
        fallbacks=int(m.get("solver_failures", 0)),
        disturbance=m.get("max_disturbance_estimate", 0.0),
    )


def _cases(names: tuple[str, ...]) -> list[tuple[str, str, str, bool]]:
    cases = []
    for name in names:
        for plant in _plants(name):
            for method in CONTROLLERS:
                cases.append((name, plant, method, True))
                if plant in ("mismatch", "payload"):
                    cases.append((name, plant, method, False))
    return cases


def _table(rows: list[dict]) -> tuple[str, list[str]]:
    exact = {(r["scenario"], r["method"]): r["deviation"] for r in rows if r["plant"] == "exact"}
    lines = [
        "| scenario | plant | controller | observer | max penetration (mm) | max deviation "
        "(mm) | / exact | bound 1.5 x exact + 1 mm | fallback ticks | largest estimate (N m) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    misses = []
    for r in rows:
        ref = exact[(r["scenario"], r["method"])]
        bound = 1.5 * ref + 1e-3
        within = r["deviation"] <= bound
        safe = r["penetration"] <= 0.05e-3
        if r["observer"] and r["plant"] != "exact" and not (within and safe):
            misses.append(f"{r['scenario']} {r['plant']} {r['method']}")
        mark = "" if r["plant"] == "exact" else (" ok" if within else " **over**")
        lines.append(
            f"| {r['scenario']} | {r['plant']} | {r['method']} | "
            f"{'on' if r['observer'] else 'off'} | {r['penetration'] * 1e3:.3f} | "
            f"{r['deviation'] * 1e3:.3f} | {r['deviation'] / ref:.2f} | "
            f"{bound * 1e3:.2f}{mark} | {r['fallbacks']} | {r['disturbance']:.2f} |"
        )
    return "\n".join(lines), misses


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"only {', '.join(QUICK)}")
    args = parser.parse_args()
    cases = _cases(QUICK if args.quick else SCENARIOS)
    with ProcessPoolExecutor(2) as pool:
        rows = list(pool.map(_one, cases))
    table, misses = _table(rows)
    verdict = (
        "Every run on a plant that is not the model, with the observer on, keeps penetration "
        "<= 0.05 mm and its deviation within 1.5 x the exact plant's + 1 mm."
        if not misses
        else "Runs with the observer on that miss penetration <= 0.05 mm or the deviation "
        "bound: " + "; ".join(misses) + "."
    )
    body = "\n".join(
        [
            "Plants: `exact` (the controller's model), `mujoco` (MuJoCo 'exact' model from the "
            "same URDF), `mismatch` (+20 % link mass and inertia, 0.5 N m s/rad viscous joint "
            "friction, state one tick late), `payload` (that and 0.5 kg at the Panda's tool). "
            "Observer: the controllers' disturbance observer "
            f"({SingleStepSettings().disturbance_bandwidth:g} rad/s, the default) on or off "
            "(`disturbance_bandwidth = 0`). The deviation is from the wall-clipped reference; "
            "'/ exact' divides by the same controller's deviation on the exact plant (observer "
            "on). The figures are simulated: they do not depend on the machine.",
            "",
            table,
            "",
            verdict,
        ]
    )
    write("robustness", "The on-line controllers on plants that are not their model", body)


if __name__ == "__main__":
    main()
