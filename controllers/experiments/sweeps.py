"""Sweeps: many variants of one scenario, run in parallel on Dask, streamed to disk.

:func:`sweep` expands a grid and/or seeded random layouts of a scenario
(:mod:`controllers.experiments.variants`), runs every variant with :func:`controllers.run` and
returns one table: the variant's parameters and its metrics, one row per variant in variant order.

Execution: ``workers=0`` runs the variants one after the other in this process; otherwise a
``dask.distributed.LocalCluster`` with ``workers`` worker processes of one thread each (default
one per core: the tick is Python, and threads would fight over the GIL), or an existing Dask
cluster at ``scheduler="tcp://host:port"`` (its workers need armguard installed). The scenario
object itself is sent to the workers, so a scenario you registered yourself sweeps too.

With ``out``, every finished variant is appended to ``out/results.jsonl`` at once, so an
interrupted sweep keeps what it had; ``resume=True`` skips the variants already there (the
sweep's definition, in ``out/sweep.json``, must be the same). At the end (and at an
interruption) the table is written as ``results.csv``, ``results.parquet`` (when pyarrow is
installed), ``results.md`` and the figure ``sweep.png``.

A variant that fails records ``status = "error"`` and its ``error`` in the table; the sweep goes
on. Metrics are bit-identical whatever runs them (serial, any number of workers) except the
timing columns :data:`TIMING_COLUMNS`.
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from controllers.experiments.methods import method as registered
from controllers.experiments.runner import run
from controllers.experiments.scenario_files import resolve_scenario
from controllers.experiments.sweep_report import (
    METRIC_COLUMNS,
    TIMING_COLUMNS,
    markdown_summary,
    write_tables,
)
from controllers.experiments.variants import (
    apply_variant,
    grid_values,
    grid_variants,
    random_variants,
)
from controllers.scenarios import Scenario
from robots.errors import InvalidParameter

__all__ = [
    "METRIC_COLUMNS",
    "TIMING_COLUMNS",
    "SweepInterrupted",
    "cores",
    "expand",
    "markdown_summary",
    "run_variant",
    "sweep",
]

_FILES = (
    "sweep.json",
    "results.jsonl",
    "results.csv",
    "results.parquet",
    "results.md",
    "sweep.png",
)


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep: what finished is on disk (``done`` of ``total`` variants)."""

    def __init__(self, done: int, total: int, out: Path | None) -> None:
        self.done, self.total, self.out = done, total, out
        where = f" in {out}; resume=True (--resume) runs the rest" if out else ""
        super().__init__(f"sweep interrupted: {done} of {total} variants done{where}")


def expand(
    scenario: Scenario,
    grid: Mapping[str, Sequence[Any]] | None = None,
    random: int = 0,
    seed: int = 0,
    method: str | None = None,
) -> list[dict[str, Any]]:
    """The variants of a sweep, numbered, each a dict of parameters.

    Every random layout (or the scenario's own, when ``random`` is 0) with every grid point,
    the grid varying fastest. Each variant carries ``variant`` (its index) and, for random
    layouts, ``seed``.
    """
    points = grid_variants(grid or {}, scenario)
    if method is not None:
        registered(method)  # InvalidParameter naming the methods there are
        for p in points:
            p.setdefault("method", method)
    layouts = random_variants(scenario, random, seed) if random else [{}]
    out = []
    for layout in layouts:
        for p in points:
            v: dict[str, Any] = {"variant": len(out)}
            if random:
                v["seed"] = int(seed)
            v.update(layout)
            v.update(p)
            out.append(v)
    return out


def run_variant(scenario: Scenario, variant: Mapping[str, Any]) -> dict[str, Any]:
    """Run one variant; its row: the variant, ``status``, ``error`` and the metrics.

    Never raises for a failing variant (except Ctrl-C): the error is the row's ``error``.
    """
    started = time.perf_counter()
    metrics: dict[str, Any] = {}
    try:
        sc, kwargs = apply_variant(scenario, variant)
        metrics = run(sc, **kwargs).metrics
        error = None
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # a failing variant is recorded, the sweep goes on
        error = exc
    return _row(variant, metrics, error, time.perf_counter() - started)


def _row(
    variant: Mapping[str, Any],
    metrics: Mapping[str, Any],
    error: BaseException | None,
    wall_time: float | None,
) -> dict[str, Any]:
    row: dict[str, Any] = dict(variant)
    row["status"] = "ok" if error is None else "error"
    row["error"] = "" if error is None else f"{type(error).__name__}: {error}"
    for key in METRIC_COLUMNS:
        value = metrics.get(key)
        row[key] = (
            None if value is None else (int(value) if key == "solver_failures" else float(value))
        )
    row["wall_time"] = wall_time
    return row


def sweep(
    scenario: Scenario | str,
    *,
    grid: Mapping[str, Sequence[Any]] | None = None,
    random: int = 0,
    seed: int = 0,
    method: str | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    out: str | os.PathLike | None = None,
    resume: bool = False,
    overwrite: bool = False,
    progress: bool | Callable[[int, int], None] = False,
    figures: bool = True,
    frame: bool | None = None,
) -> Any:
    """Run every variant of ``scenario`` and return the table.

    Args:
        scenario: A :class:`~controllers.scenarios.Scenario`, its registered name, or the path
            of a scenario file (``.toml``).
        grid: Parameter name to values (:func:`~.variants.parameter_names`), e.g.
            ``{"kp": [35, 95, 200], "dt": [0.001, 0.002]}``.
        random: Number of seeded random layouts (:func:`~.variants.random_variants`);
            with a grid, every layout runs every grid point.
        seed: Seed of the random layouts.
        method: The method of every variant (default the scenario's; a grid may sweep it).
        workers: 0 runs serially in this process; K > 0 a local Dask cluster of K single-thread
            worker processes; None one per core (:func:`cores`).
        scheduler: Address of an existing Dask scheduler (``"tcp://host:port"``) instead of a
            local cluster.
        out: Folder to stream results into and write the tables and figure to (None: nothing
            written; then no resume).
        resume: Skip the variants already in ``out/results.jsonl``.
        overwrite: Start afresh even if ``out`` holds results.
        progress: True for a progress bar on stderr, or ``progress(done, total)``.
        figures: Write ``sweep.png``.
        frame: Return a pandas DataFrame (default: when pandas is installed) or a list of dicts.

    Returns:
        One row per variant, in variant order (see the module docstring for the columns).

    Raises:
        InvalidParameter: a bad grid, count, seed, method, worker count or folder state.
        SweepInterrupted: Ctrl-C; the finished rows are on disk (it is a KeyboardInterrupt).
    """
    sc = resolve_scenario(scenario)
    _check_arguments(sc, scenario, workers, scheduler, resume, out)
    variants = expand(sc, grid, random, seed, method)
    definition = {
        "scenario": sc.name,
        "robot": sc.robot,
        "grid": _jsonable(grid or {}),
        "random": int(random),
        "seed": int(seed),
        "method": method,
        "variants": len(variants),
    }
    folder = None if out is None else Path(out)
    done: dict[int, dict[str, Any]] = {}
    if folder is not None:
        done = _prepare(folder, definition, resume, overwrite)
    todo = [v for v in variants if v["variant"] not in done]
    try:
        _stream(sc, todo, done, len(variants), workers, scheduler, folder, progress)
    except KeyboardInterrupt:
        if folder is not None:
            write_tables(folder, _ordered(done), definition, figures=figures)
        raise SweepInterrupted(len(done), len(variants), folder) from None
    rows = _ordered(done)
    if folder is not None:
        write_tables(folder, rows, definition, figures=figures)
    return _as_table(rows, frame)


def _check_arguments(sc: Any, scenario: Any, workers: Any, scheduler: Any, resume: bool, out: Any):
    if not isinstance(sc, Scenario):
        raise InvalidParameter("scenario", scenario, "a Scenario or a registered name")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 0
    ):
        raise InvalidParameter("workers", workers, "0 (serial), a number of processes, or None")
    if scheduler is not None and workers is not None:
        raise InvalidParameter("workers", workers, "None with scheduler= (the cluster has its own)")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler):
        raise InvalidParameter("scheduler", scheduler, "a Dask scheduler address, tcp://host:port")
    if resume and out is None:
        raise InvalidParameter("resume", resume, "False without out= (nothing to resume from)")


def _stream(sc, todo, done, total, workers, scheduler, folder, progress) -> None:
    """Run ``todo``, each finished row into ``done`` and ``folder/results.jsonl`` at once."""
    report = _progress(progress, total)
    report(len(done), total)
    sink = None if folder is None else open(folder / "results.jsonl", "a", encoding="utf-8")
    try:
        for row in _execute(sc, todo, workers, scheduler):
            done[row["variant"]] = row
            if sink is not None:
                sink.write(json.dumps(row) + "\n")
                sink.flush()
            report(len(done), total)
    finally:
        if sink is not None:
            sink.close()
        close = getattr(report, "close", None)
        if close is not None:
            close()


def _ordered(done: Mapping[int, dict[str, Any]]) -> list[dict[str, Any]]:
    return [done[k] for k in sorted(done)]


def _jsonable(grid: Mapping[str, Any]) -> dict[str, list]:
    return {
        str(k): [x.item() if isinstance(x, np.generic) else x for x in v]
        for k, v in grid_values(grid).items()
    }


def _prepare(folder: Path, definition: dict, resume: bool, overwrite: bool) -> dict:
    """Make ``folder`` ready; the rows already done (when resuming)."""
    folder.mkdir(parents=True, exist_ok=True)
    spec, results = folder / "sweep.json", folder / "results.jsonl"
    if results.exists() and not (resume or overwrite):
        raise InvalidParameter(
            "out",
            str(folder),
            "a folder without results, or resume=True "
            "(--resume) to continue them, or overwrite=True "
            "(--overwrite)",
        )
    done: dict[int, dict[str, Any]] = {}
    if resume and results.exists():
        old = json.loads(spec.read_text()) if spec.exists() else None
        if old != definition:
            raise InvalidParameter(
                "resume", True, f"the same sweep as {spec} ({old}); this one is {definition}"
            )
        for line in results.read_text(encoding="utf-8").splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut by the interruption: that variant runs again
            done[int(row["variant"])] = row
        # rewrite without a torn last line
        results.write_text("".join(json.dumps(done[k]) + "\n" for k in sorted(done)))
    else:
        for name in _FILES:
            (folder / name).unlink(missing_ok=True)
    spec.write_text(json.dumps(definition, indent=2) + "\n")
    return done


def _execute(sc: Scenario, todo: list[dict[str, Any]], workers: int | None, scheduler: str | None):
    """Yield the rows of ``todo`` as they finish."""
    if not todo:
        return
    if workers == 0:
        for v in todo:
            yield run_variant(sc, v)
        return
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        # loopback only (scheduler, workers, its HTTP port on a free port); the workers' own
        # log lines (a heartbeat racing the shutdown) are not the user's business: a variant's
        # failure is its row's error, a lost worker its future's
        cluster = LocalCluster(
            n_workers=workers or cores(),
            threads_per_worker=1,
            processes=True,
            dashboard_address="127.0.0.1:0",
            silence_logs=logging.CRITICAL,
        )
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        scattered = client.scatter(sc, broadcast=True)
        futures = {client.submit(run_variant, scattered, v, pure=False): v for v in todo}
        for future in as_completed(futures):
            try:
                yield future.result()
            except Exception as exc:  # the worker died (or the cluster lost the task)
                yield _row(futures[future], {}, exc, None)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def cores() -> int:
    """The cores this process may run on (its CPU affinity; a container's share, not the host's)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _progress(progress: bool | Callable[[int, int], None], total: int):
    if callable(progress):
        return progress
    if not progress:
        return lambda done, total: None
    from tqdm import tqdm

    bar = tqdm(total=total, unit="variant", dynamic_ncols=True, leave=True)

    def report(done: int, total: int) -> None:
        bar.n = done
        bar.refresh()

    report.close = bar.close  # type: ignore[attr-defined]
    return report


def _as_table(rows: list[dict[str, Any]], frame: bool | None) -> Any:
    if frame is False:
        return rows
    try:
        import pandas as pd
    except ImportError:
        if frame:
            raise InvalidParameter(
                "frame", frame, "False or None when pandas is not installed"
            ) from None
        return rows
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- tables
