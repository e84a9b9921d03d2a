"""Falsification: a search for start states from which a controller takes the arm in.

:func:`falsify` searches a cell's uncertain parameters for cases where a method takes a checked
point into an obstacle. It counts only *viable* cases, those from which some controller keeps
the arm clear: the plain brake (:class:`~controllers.laws.PlainBrake`, computed torque toward
rest within the torque limits) run from the same start on the same plant keeps clear of every
obstacle, within the joint limits, and comes to rest (on a plant that is not the model, the
plain brake with the on-line forms' disturbance observer: :func:`_witness`). A case is built
from a vector ``x`` in ``[0, 1]^d`` (:func:`case_from`):

- the start configuration anywhere inside the joint limits, the start velocity up to 0.8 of the
  velocity limits (near-stretched and near-folded starts included);
- an adversarial wall beside the cell's own obstacles, its normal facing the tool's start
  velocity and tilted, placed a margin of 0-20 mm past where the plain brake from that start
  comes closest (the brake keeps clear of it by that margin);
- the reference: a straight line from the tool to 0-10 cm past the wall in 0.05-0.3 s, then
  held there.

The method runs the case on the plant (``plant=``), and the objective is its smallest clearance
(m) over every obstacle; a case that is not viable scores +1 m, so the search moves away from
it, and is not counted. The search is CMA-ES (``cma``, bounded to the unit box; ``seed`` fixes
it), one generation at a time, its cases run in this process or on Dask workers. Every case is
appended to ``out/falsify.jsonl`` as it finishes; ``resume=True`` replays that file into the
search (the same seed asks the same cases) and goes on. At the end the worst viable cases are
written as scenario files (``worst_1.toml``...) that ``armguard run`` replays to the same
clearance, and ``falsify.md`` sums it up.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from collections.abc import Callable
from pathlib import Path as FilePath
from typing import Any, NamedTuple

import numpy as np

from avoidance.geometry import Wall
from avoidance.paths import Hold, Line, Sequence
from avoidance.points import PointSet, point_clearances
from controllers.experiments.falsify_geometry import geometry_clearance, nearest_along
from controllers.experiments.methods import method as registered
from controllers.experiments.runner import run
from controllers.experiments.scenario_files import resolve_scenario, write_scenario
from controllers.scenarios import Scenario
from robots.errors import ArmguardError, InvalidParameter

__all__ = ["DURATION", "FalsifyResult", "case_from", "evaluate", "falsify"]

DURATION = 0.4  #: s: a case's run
_NOT_VIABLE = 1.0  # m: a case the plain brake does not keep clear scores this
_SPEED, _MARGIN, _BEHIND = 0.8, 0.02, 0.1  # of the velocity limits; m; m
_AT_REST = 1e-2  # rad/s: the brake's end speed that counts as at rest
_TILT = 0.6  # the wall normal's tilt off the tool's velocity


class FalsifyResult(NamedTuple):
    """What a search found.

    Attributes:
        rows: One dict per case evaluated, in order (``index``, ``x``, ``viable``, ``why``,
            ``brake_clearance``, ``q0`` and ``v0`` (the start, rad and rad/s),
            ``min_clearance``, ``max_penetration``, ``score``).
        worst: The worst viable cases, deepest first, as ``(row, scenario)``.
        files: The scenario files written (one per worst case), if ``out`` was given.
    """

    rows: list[dict[str, Any]]
    worst: list[tuple[dict[str, Any], Scenario]]
    files: list[FilePath]

    @property
    def viable(self) -> int:
        """Viable cases evaluated."""
        return sum(1 for r in self.rows if r["viable"])

    @property
    def penetrating(self) -> list[dict[str, Any]]:
        """The viable cases whose run went in (by more than 0.05 mm)."""
        return [r for r in self.rows if r["viable"] and r["max_penetration"] > 0.05e-3]


def dimensions(robot: Any) -> int:
    """The length of a case's parameter vector for ``robot``."""
    return robot.nq + robot.nv + 7


def _limits(robot: Any) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = robot.lower_position_limit.copy(), robot.upper_position_limit.copy()
    wide = ~np.isfinite(lo) | ~np.isfinite(hi) | (hi - lo > 2 * np.pi)
    lo[wide], hi[wide] = -np.pi, np.pi
    return lo, hi


def _start(robot: Any, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The start configuration and velocity of the parameters ``x``."""
    nq, nv = robot.nq, robot.nv
    lo, hi = _limits(robot)
    q0 = lo + x[:nq] * (hi - lo)
    direction = 2.0 * x[nq : nq + nv] - 1.0
    v0 = direction * _SPEED * robot.velocity_limit * x[nq + nv]
    return q0, v0


def case_from(sc: Scenario, x: Any, plant: Any = None) -> tuple[Scenario | None, dict[str, Any]]:
    """The case of the parameters ``x`` (``dimensions(robot)`` numbers in [0, 1]) in cell ``sc``.

    Returns ``(scenario, info)``: the case as a scenario (None if it is not viable) and what
    was measured building it (``why`` it is not viable, the brake's clearance, m).
    """
    robot = sc.load_robot()
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    if x.shape != (dimensions(robot),):
        raise InvalidParameter("x", x, f"{dimensions(robot)} numbers in [0, 1]")
    q0, v0 = _start(robot, x)
    points = list(sc.points) if sc.points else None
    pts = PointSet(robot, points)
    x0 = robot.ee_position(q0)
    at_rest = dataclasses.replace(sc, q0=tuple(q0), v0=tuple(v0), hold=0.0, path=Hold(x0, DURATION))
    brake = run(at_rest, method=_witness(plant), plant=plant)
    info: dict[str, Any] = {"why": "", "brake_clearance": float("nan"), "q0": [*map(float, q0)]}
    info["v0"] = [*map(float, v0)]
    lo, hi = robot.lower_position_limit, robot.upper_position_limit
    if np.any(brake.q < lo) or np.any(brake.q > hi):
        return None, {**info, "why": "the brake leaves the joint limits"}
    if np.abs(brake.v[-1]).max() > _AT_REST:
        return None, {**info, "why": "the brake is still moving"}
    if sc.walls and brake.metrics["min_clearance"] < 0.0:
        return None, {**info, "why": "the brake enters the cell's obstacles"}
    if sc.geometry is not None and brake.metrics["min_geometry_clearance"] < 0.0:
        return None, {**info, "why": "the brake takes the geometry into an obstacle"}
    wall, margin = _wall(robot, q0, v0, x, pts, brake.q, sc.geometry)
    if wall is None:
        return None, {**info, "why": "the tool does not move"}
    target = x0 - wall.normal * (x0 @ wall.normal - wall.offset + _BEHIND * x[-2])
    duration = 0.05 + 0.25 * x[-1]
    path = Sequence([Line(x0, target, duration), Hold(target, DURATION - duration)])
    case = dataclasses.replace(
        at_rest,
        name=f"{sc.name}-falsify",
        walls=(*sc.walls, wall),
        path=path,
        description=f"{sc.name}: a fast start, a wall {margin * 1e3:.1f} mm past the plain brake",
        figure="",
        tags=("falsify",),
    )
    if sc.geometry is None:
        clear = point_clearances(robot, brake.q, [wall], points).min()
    else:
        clear = nearest_along(robot, sc.geometry, brake.q, wall.normal) - wall.offset
    return case, {**info, "brake_clearance": float(clear)}


def _witness(plant: Any) -> str:
    """The brake that says a start can be kept clear: the plain brake on the model's plant.

    On a plant that is not the model the plain brake compensates the model's gravity and the
    arm sinks (0.1-0.15 rad/s on the mismatched CRS arm, held only by its friction); the
    witness there is the plain brake with the on-line forms' disturbance observer.
    """
    return "plain-brake" if plant in (None, "exact") else "observed-brake"


def _wall(robot, q0, v0, x, pts: PointSet, brake_q, geometry=None) -> tuple[Wall | None, float]:
    """The adversarial wall: facing the tool's start velocity, a margin past the brake.

    Past the checked points, or past the collision geometry where the cell keeps it
    (``geometry``, :func:`~.falsify_geometry.nearest_along`).
    """
    xd = robot.ee_jacobian(q0) @ v0
    if np.linalg.norm(xd) < 1e-9:
        return None, 0.0
    tilt = _TILT * (2.0 * x[-5:-2] - 1.0)
    normal = -xd / np.linalg.norm(xd) + tilt
    planar = len(pts.points) and all(
        np.allclose(robot.frame_jacobian(q0, p.frame)[2], 0.0) for p in pts.points
    )
    if planar:
        normal[2] = 0.0
    normal /= np.linalg.norm(normal)
    if geometry is not None:
        closest = nearest_along(robot, geometry, brake_q, normal)
    else:
        places = np.array([pts.positions_at(q) for q in brake_q])  # (K, m, 3)
        closest = float((places @ normal - pts.radii[None, :]).min())
    margin = _MARGIN * x[-4]
    return Wall(normal, closest - margin, name="adversarial wall"), margin


def evaluate(sc: Scenario, method: str, x: Any, plant: Any = None) -> dict[str, Any]:
    """Run the case of ``x`` in cell ``sc`` with ``method``: its row (:class:`FalsifyResult`)."""
    case, info = case_from(sc, x, plant)
    row = {"x": [float(v) for v in np.clip(x, 0.0, 1.0)], "viable": case is not None, **info}
    if case is None:
        return {**row, "min_clearance": float("nan"), "max_penetration": 0.0, "score": _NOT_VIABLE}
    try:
        result = run(case, method=method, plant=plant)
    except ArmguardError as exc:  # a reference the method cannot take (out of reach, say)
        why = f"the method cannot run it: {exc}"
        return {
            **row,
            "viable": False,
            "why": why,
            "min_clearance": float("nan"),
            "max_penetration": 0.0,
            "score": _NOT_VIABLE,
        }
    clear = float(result.metrics["min_clearance"])
    if case.geometry is not None:  # every tick's
        robot = case.load_robot()
        clear = min(clear, geometry_clearance(robot, case, result.q, result.t))
    pen = max(0.0, -clear)
    return {**row, "min_clearance": clear, "max_penetration": pen, "score": clear}


def falsify(
    cell: Scenario | str,
    method: str | None = None,
    *,
    budget: int = 200,
    seed: int = 0,
    out: str | FilePath | None = None,
    resume: bool = False,
    workers: int = 0,
    plant: Any = None,
    keep: int = 5,
    progress: bool | Callable[[int, int], None] = False,
) -> FalsifyResult:
    """Search ``cell`` for viable cases where ``method`` goes in (the module docstring).

    Args:
        cell: A scenario, its name, or a scenario file.
        method: The method searched (default: the cell's).
        budget: Cases to evaluate (viable or not).
        seed: The search's seed.
        out: A folder for the log, the worst cases' scenario files and the summary.
        resume: Replay ``out/falsify.jsonl`` and go on (same cell, method, seed and plant).
        workers: Dask worker processes (0: this process).
        plant: The plant (:func:`controllers.run`'s ``plant=``; default the exact model).
        keep: How many of the worst viable cases are kept (and written).
        progress: A progress bar (True), a ``progress(done, total)`` callable, or nothing.

    Raises:
        InvalidParameter: a bad argument, or a log to resume of another search.
    """
    sc = resolve_scenario(cell)
    name = registered(method or sc.method).name
    if not isinstance(budget, int) or budget < 1:
        raise InvalidParameter("budget", budget, "an integer >= 1 (cases to evaluate)")
    folder = None if out is None else FilePath(out)
    definition = {"cell": sc.name, "method": name, "seed": int(seed), "plant": repr(plant)}
    done = _log(folder, definition, resume)
    search = _Search(sc, name, plant, int(seed), workers)
    report = _bar(progress, budget)
    rows: list[dict[str, Any]] = []
    try:
        while len(rows) < budget:
            xs = search.ask(budget - len(rows))
            first = len(rows)
            logged = _replayed(done[first : first + len(xs)], xs)
            fresh = search.run(xs[len(logged) :])
            for i, row in enumerate(fresh):
                row["index"] = first + len(logged) + i
                _append(folder, row)
            batch = [*logged, *fresh]
            search.tell(xs, [r["score"] for r in batch])
            rows.extend(batch)
            report(len(rows), budget)
    finally:
        search.close()
        getattr(report, "close", lambda: None)()
    return _finish(sc, rows, folder, keep, plant, name)


class _Search:
    """CMA-ES over the unit box, its generations run here or on Dask."""

    def __init__(self, sc: Scenario, method: str, plant: Any, seed: int, workers: int) -> None:
        import cma

        d = dimensions(sc.load_robot())
        options = {"bounds": [0.0, 1.0], "seed": seed + 1, "verbose": -9}
        self.es = cma.CMAEvolutionStrategy(np.full(d, 0.5), 0.3, options)
        self.sc, self.method, self.plant, self.client = sc, method, plant, None
        if workers:
            from dask.distributed import Client, LocalCluster

            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address="127.0.0.1:0",
                silence_logs=logging.CRITICAL,
            )
            self.client = Client(cluster)

    def ask(self, left: int) -> list[np.ndarray]:
        return list(self.es.ask())[:left]

    def run(self, xs: list[np.ndarray]) -> list[dict[str, Any]]:
        if self.client is None:
            return [evaluate(self.sc, self.method, x, self.plant) for x in xs]
        futures = [
            self.client.submit(evaluate, self.sc, self.method, x, self.plant, pure=False)
            for x in xs
        ]
        return [f.result() for f in futures]

    def tell(self, xs: list[np.ndarray], scores: list[float]) -> None:
        if len(xs) == self.es.popsize:
            self.es.tell(xs, scores)

    def close(self) -> None:
        if self.client is not None:
            cluster = self.client.cluster
            self.client.close()
            cluster.close()


def _log(folder: FilePath | None, definition: dict, resume: bool) -> list[dict[str, Any]]:
    """The rows logged before (resume), the log started afresh otherwise."""
    if folder is None:
        return []
    folder.mkdir(parents=True, exist_ok=True)
    spec, log = folder / "falsify.json", folder / "falsify.jsonl"
    if resume and spec.exists():
        if json.loads(spec.read_text()) != definition:
            raise InvalidParameter("resume", True, f"the search logged in {folder}: {definition}")
        rows = [json.loads(line) for line in log.read_text().splitlines()] if log.exists() else []
        return sorted(rows, key=lambda r: r["index"])
    spec.write_text(json.dumps(definition))
    log.write_text("")
    return []


def _replayed(logged: list[dict[str, Any]], xs: list[np.ndarray]) -> list[dict[str, Any]]:
    """The logged rows of the cases asked again, checked to be those cases."""
    for row, x in zip(logged, xs, strict=False):
        if not np.allclose(row["x"], np.clip(x, 0.0, 1.0), atol=1e-12):
            raise InvalidParameter("resume", True, "a log of this search (its cases differ)")
    return logged


def _append(folder: FilePath | None, row: dict[str, Any]) -> None:
    if folder is not None:
        with open(folder / "falsify.jsonl", "a") as f:
            f.write(json.dumps(row) + "\n")


def _bar(progress: Any, total: int) -> Callable[[int, int], None]:
    if callable(progress):
        return progress
    if not progress:
        return lambda done, total: None
    from tqdm import tqdm

    bar = tqdm(total=total, unit="case", dynamic_ncols=True)

    def report(done: int, total: int) -> None:
        bar.n = done
        bar.refresh()

    report.close = bar.close  # type: ignore[attr-defined]
    return report


def _finish(sc, rows, folder, keep, plant, method) -> FalsifyResult:
    """The worst viable cases rebuilt as scenarios, written with the summary."""
    viable = sorted((r for r in rows if r["viable"]), key=lambda r: r["min_clearance"])
    worst, files = [], []
    for rank, row in enumerate(viable[:keep], start=1):
        case, _ = case_from(sc, row["x"], plant)
        case = dataclasses.replace(case, name=f"{sc.name}-falsify-{rank}", method=method)
        worst.append((row, case))
        if folder is not None:
            files.append(write_scenario(case, folder / f"worst_{rank}.toml"))
    result = FalsifyResult(rows, worst, files)
    if folder is not None:
        (folder / "falsify.md").write_text(summary(result, sc.name, method, plant))
    return result


def summary(result: FalsifyResult, cell: str, method: str, plant: Any = None) -> str:
    """A markdown summary of a search: its counts and its worst cases."""
    lines = [
        f"# Falsification of `{method}` in `{cell}`" + (f" on the {plant} plant" if plant else ""),
        "",
        f"- cases evaluated: {len(result.rows)}, viable (the plain brake keeps clear): "
        f"{result.viable}",
        f"- viable cases that went in by more than 0.05 mm: {len(result.penetrating)}",
        "",
        "| rank | smallest clearance (mm) | plain brake's (mm) | case |",
        "|---|---|---|---|",
    ]
    for rank, (row, _) in enumerate(result.worst, start=1):
        lines.append(
            f"| {rank} | {row['min_clearance'] * 1e3:.3f} | {row['brake_clearance'] * 1e3:.3f} "
            f"| {row['index']} |"
        )
    return "\n".join(lines) + "\n"
