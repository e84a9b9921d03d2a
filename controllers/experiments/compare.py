"""``armguard compare``: the thesis's pipelines and armguard's controllers on one scenario.

:func:`compare` runs, on the same scenario, the thesis-style global pipeline
(``"global-clip"``), the thesis-style local law (``"thesis-local"`` at the scenario's update
step), armguard's global planner (``"global-optimize"``) and armguard's local QP (``"local"``),
and, for the planar circle (and any scenario asked), the thesis's step-size sweep of the local
law (SPEC 8: 1, 2, 5, 10, 20 ms). It returns one row per run and writes ``compare.md``,
``compare.json`` and ``compare.png`` (the executed tool paths overlaid on the reference and the
walls).

Compute time: the planning time for the global methods, the median tick time for the local QP
(the thesis-style law is a clip and an IK per update step, reported as its simulation time per
tick).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path as FilePath
from typing import Any

from controllers.experiments.methods import method as registered
from controllers.experiments.methods import unsupported
from controllers.experiments.runner import run
from controllers.experiments.scenario_files import resolve_scenario
from controllers.scenarios import Scenario
from controllers.simulation import SimulationResult
from controllers.viz.plots import comparison_figure

__all__ = ["PIPELINES", "PLANT_PIPELINES", "SWEEP_STEPS", "compare", "write_comparison"]

#: (label, method) of the four pipelines, in the order of the table.
PIPELINES = (
    ("thesis global (clip + IK)", "global-clip"),
    ("thesis local (clip every update step)", "thesis-local"),
    ("armguard global-optimize", "global-optimize"),
    ("armguard local QP", "local"),
)
#: With a plant that is not the model: the pipelines, and armguard's single-step QP.
PLANT_PIPELINES = (*PIPELINES, ("armguard single-step QP", "single-step"))
#: SPEC 8's update steps of the thesis-style local law (s).
SWEEP_STEPS = (0.001, 0.002, 0.005, 0.01, 0.02)


def _row(label: str, method: str, result: SimulationResult) -> dict[str, Any]:
    m = result.metrics
    kind = registered(method).compute
    if kind == "planning":
        compute, what = m.get("planning_time", float("nan")), "planning"
    elif kind == "tick":
        compute, what = m.get("median_tick_time", float("nan")), "median tick"
    else:
        compute, what = m["simulation_time"] / max(len(result.t), 1), "per tick (whole loop)"
    return {
        "pipeline": label,
        "method": method,
        "max_penetration_m": m["max_penetration"],
        "max_deviation_m": m["max_deviation"],
        "rms_error_m": m["rms_tracking_error"],
        "peak_torque_path_Nm": m["peak_torque_path"],
        "compute_time_s": float(compute),
        "compute_what": what,
        "solver_failures": m.get("solver_failures", 0),
    }


def compare(
    scenario: Scenario | str,
    *,
    sweep: bool | None = None,
    progress: Callable[[str], None] | None = None,
    plant: str | None = None,
) -> tuple[list[dict[str, Any]], dict[str, SimulationResult]]:
    """Run the four pipelines (and the step-size sweep) on ``scenario``.

    Args:
        scenario: A scenario or its name; a pipeline whose method cannot run it is left out,
            with a row saying why (:func:`~controllers.experiments.methods.unsupported`).
        sweep: Run the thesis law's step-size sweep; default for the planar circle scenarios.
        progress: Called with the label of each run as it starts.
        plant: A plant that is not the model (a name of :data:`~controllers.plants.PLANTS`
            other than ``"exact"``): every pipeline of :data:`PLANT_PIPELINES` then runs on
            the exact model and on it, side by side (rows with a ``"plant"`` key; the plant's
            results under ``"LABEL [PLANT]"``).

    Returns:
        The table rows (dicts, SI units in the keys) and the results by label.
    """
    sc = resolve_scenario(scenario)
    if sweep is None:
        sweep = sc.robot == "planar_2link" and sc.path.__class__.__name__ == "Circle"
    rows, results = [], {}
    plants = ("exact",) if plant in (None, "exact") else ("exact", plant)
    for label, method in PIPELINES if len(plants) == 1 else PLANT_PIPELINES:
        why = unsupported(registered(method), sc)
        if why is not None:
            rows.append({"pipeline": label, "method": method, "skipped": why})
            continue
        for name in plants:
            key = label if name == "exact" else f"{label} [{name}]"
            if progress:
                progress(key)
            results[key] = r = run(sc, method, plant=name)
            rows.append(_row(label, method, r) | ({"plant": name} if len(plants) > 1 else {}))
    if sweep and unsupported(registered("thesis-local"), sc) is None:
        for step in SWEEP_STEPS:
            label = f"thesis local, update step {step * 1e3:g} ms"
            if progress:
                progress(label)
            r = run(sc, "thesis-local", update_step=step)
            results[label] = r
            rows.append(_row(label, "thesis-local", r))
    return rows, results


def write_comparison(
    scenario: Scenario | str,
    rows: Sequence[dict[str, Any]],
    results: dict[str, SimulationResult],
    folder: str | FilePath,
) -> list[FilePath]:
    """Write ``compare.md``, ``compare.json`` and ``compare.png`` to ``folder``."""
    sc = resolve_scenario(scenario)
    folder = FilePath(folder)
    folder.mkdir(parents=True, exist_ok=True)
    md = folder / "compare.md"
    md.write_text(markdown_table(sc, rows))
    js = folder / "compare.json"
    js.write_text(json.dumps({"scenario": sc.name, "rows": list(rows)}, indent=2) + "\n")
    png = folder / "compare.png"
    pipelines = {label for label, _ in PIPELINES}
    comparison_figure(sc, {k: v for k, v in results.items() if k in pipelines}, png)
    return [md, js, png]


def markdown_table(sc: Scenario, rows: Sequence[dict[str, Any]]) -> str:
    """The comparison as a markdown table (mm, N m, ms)."""
    plants = any("plant" in r for r in rows)
    lines = [
        f"# {sc.name}: {sc.description}",
        "",
        "| pipeline | " + ("plant | " if plants else "") + "max penetration (mm) | max "
        "deviation (mm) | RMS (mm) | peak torque on the path (N m) | compute (ms) |",
        "|---|---|---|---|---|---|" + ("---|" if plants else ""),
    ]
    for r in rows:
        plant = f"{r.get('plant', '-')} | " if plants else ""
        if "skipped" in r:
            lines.append(f"| {r['pipeline']} | {plant}- | - | - | - | not run: {r['skipped']} |")
            continue
        lines.append(
            f"| {r['pipeline']} | {plant}{r['max_penetration_m'] * 1e3:.3f} | "
            f"{r['max_deviation_m'] * 1e3:.3f} | {r['rms_error_m'] * 1e3:.3f} | "
            f"{r['peak_torque_path_Nm']:.1f} | {r['compute_time_s'] * 1e3:.3g} "
            f"({r['compute_what']}) |"
        )
    return "\n".join(lines) + "\n"
