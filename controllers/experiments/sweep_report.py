"""A sweep's tables on disk: ``results.csv``, ``results.parquet``, ``results.md``, ``sweep.png``."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from controllers.experiments.variants import UNITS

__all__ = ["METRIC_COLUMNS", "TIMING_COLUMNS", "columns", "markdown_summary", "write_tables"]

#: The metrics every row carries (None where the method has no such figure).
METRIC_COLUMNS = (
    "max_penetration",
    "min_clearance",
    "max_deviation",
    "rms_tracking_error",
    "peak_torque",
    "peak_torque_path",
    "solver_failures",
    "median_tick_time",
    "p99_tick_time",
    "simulation_time",
)
#: Columns that are measured times (s), and so differ from run to run.
TIMING_COLUMNS = ("median_tick_time", "p99_tick_time", "simulation_time", "wall_time")


def columns(rows: list[dict[str, Any]]) -> list[str]:
    """Every column of ``rows``, in order of first appearance."""
    seen: dict[str, None] = {}
    for r in rows:
        seen.update(dict.fromkeys(r))
    return list(seen)


def write_tables(
    folder: Path, rows: list[dict[str, Any]], definition: dict, *, figures: bool = True
) -> list[Path]:
    """``results.csv``, ``results.parquet`` (with pyarrow), ``results.md``, ``sweep.png``."""
    import csv

    folder = Path(folder)
    cols = columns(rows)
    written = []
    with open(folder / "results.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in cols})
    written.append(folder / "results.csv")
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        pass
    else:
        table = pa.Table.from_pylist([{k: r.get(k) for k in cols} for r in rows])
        pq.write_table(table, folder / "results.parquet")
        written.append(folder / "results.parquet")
    (folder / "results.md").write_text(markdown_summary(rows, definition))
    written.append(folder / "results.md")
    if figures and rows:
        from controllers.viz.plots import sweep_figure

        swept = list(definition.get("grid") or {})
        if sweep_figure(rows, swept, folder / "sweep.png", UNITS) is not None:
            written.append(folder / "sweep.png")
    return written


def _fmt(value: Any, scale: float = 1.0, digits: int = 6) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, float):
        return f"{value * scale:.{digits}g}"
    return str(value)


def markdown_summary(
    rows: list[dict[str, Any]], definition: Mapping[str, Any], max_rows: int = 64
) -> str:
    """The sweep as markdown: what ran, the worst cases, and the table (or its worst rows)."""
    ok = [r for r in rows if r.get("status") == "ok"]
    failed = [r for r in rows if r.get("status") != "ok"]
    lines = _what_ran(rows, ok, failed, definition)
    if ok:
        lines += _worst_cases(ok)
    if failed:
        lines += ["Failed variants:", ""]
        lines += [f"- variant {r['variant']}: {r.get('error')}" for r in failed[:20]]
        lines.append("")
    return "\n".join(lines + _table(rows, ok, max_rows)) + "\n"


def _what_ran(rows, ok, failed, definition: Mapping[str, Any]) -> list[str]:
    grid = definition.get("grid") or {}
    what = [
        f"{len(rows)} of {definition.get('variants')} variants done",
        f"{len(ok)} ok",
        f"{len(failed)} failed",
    ]
    if definition.get("random"):
        what.append(f"{definition['random']} random layouts, seed {definition['seed']}")
    if grid:
        what.append("grid " + ", ".join(f"{k} = {v}" for k, v in grid.items()))
    if definition.get("method"):
        what.append(f"method {definition['method']}")
    head = f"# Sweep of {definition.get('scenario')} ({definition.get('robot')})"
    return [head, "", "; ".join(what) + ".", ""]


def _worst_cases(ok: list[dict[str, Any]]) -> list[str]:
    def worst(key: str) -> dict[str, Any]:
        return max(ok, key=lambda r: r[key] if r.get(key) is not None else -np.inf)

    pen, dev = worst("max_penetration"), worst("max_deviation")
    clear = min(r["min_clearance"] for r in ok if r.get("min_clearance") is not None)
    where = f"(variant {pen['variant']})" if pen["max_penetration"] > 0.0 else "(none)"
    median = np.median([r["max_deviation"] for r in ok]) * 1e3
    lines = [
        f"- worst penetration: {pen['max_penetration'] * 1e3:.3f} mm {where}; smallest "
        f"clearance {clear * 1e3:.3f} mm",
        f"- worst deviation from the clipped reference: {dev['max_deviation'] * 1e3:.2f} mm "
        f"(variant {dev['variant']}); median {median:.2f} mm",
        f"- variants with any penetration > 0.1 mm: {sum(r['max_penetration'] > 1e-4 for r in ok)}",
        f"- solver fallback ticks, all variants: {sum(r.get('solver_failures') or 0 for r in ok)}",
    ]
    ticks = [r["median_tick_time"] for r in ok if r.get("median_tick_time") is not None]
    if ticks:
        lines.append(f"- median controller tick: {np.median(ticks) * 1e6:.0f} us")
    return [*lines, ""]


_HEAD = (
    "status",
    "penetration (mm)",
    "clearance (mm)",
    "max dev (mm)",
    "RMS (mm)",
    "peak torque (N m)",
    "fallbacks",
    "tick (us)",
)
_CELLS = (
    ("max_penetration", 1e3, 3),
    ("min_clearance", 1e3, 3),
    ("max_deviation", 1e3, 3),
    ("rms_tracking_error", 1e3, 3),
    ("peak_torque", 1.0, 4),
    ("solver_failures", 1.0, 6),
    ("median_tick_time", 1e6, 3),
)


def _table(rows, ok, max_rows: int) -> list[str]:
    """Every row, or the 10 worst (penetration, then deviation) of a long sweep."""
    skip = ("variant", "seed", "status", "error", *METRIC_COLUMNS, *TIMING_COLUMNS)
    params = [k for k in columns(rows) if k not in skip]
    lines = []
    shown = rows
    if len(rows) > max_rows:

        def badness(r: dict[str, Any]) -> float:
            return -(r.get("max_penetration") or 0.0) - 1e-3 * (r.get("max_deviation") or 0.0)

        shown = sorted(ok, key=badness)[:10]
        lines += ["The 10 worst variants (penetration, then deviation):", ""]
    head = ["variant", *params, *_HEAD]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in shown:
        cells = [str(r["variant"]), *(_fmt(r.get(k)) for k in params), str(r.get("status"))]
        cells += [_fmt(r.get(key), scale, digits) for key, scale, digits in _CELLS]
        lines.append("| " + " | ".join(cells) + " |")
    return lines
