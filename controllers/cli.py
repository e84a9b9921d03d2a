"""The ``armguard`` command: check, robots, list, run, compare, sweep, falsify, export.

Each subcommand's ``--help`` says what it does and ends with examples (its parser in
:mod:`controllers.cli_parser`, the texts in :mod:`controllers.cli_help`);
``docs/getting-started.md`` has the table. Errors are one line on stderr and exit code 2;
Ctrl-C during ``run`` saves the partial result and exits 130, during ``sweep`` keeps every
finished variant and exits 130.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

import robots
from controllers.cli_parser import build_parser, parse_grid
from controllers.experiments.catalogue import print_methods, print_robots, print_scenarios
from controllers.experiments.compare import compare, markdown_table, write_comparison
from controllers.experiments.falsify_cli import falsify_command
from controllers.experiments.runner import run
from controllers.experiments.scenario_files import resolve_scenario, scenario_text
from controllers.viz.playback import Playback
from controllers.viz.plots import save_figures
from controllers.viz.viewer_server import LOOPBACK
from robots.analytic import INCH
from robots.crosscheck import crosscheck, random_states
from robots.errors import ArmguardError

__all__ = ["main", "parse_grid"]

#: Configurations named in SPEC: the start q = 0 and the path starts of the scenarios.
_THESIS_CONFIGURATIONS = {
    "planar_2link": {
        "q = 0 (stretched, start point (2, 0) m)": [0.0, 0.0],
        "q_s of the circle, path start (0.75, 0) m": [-1.186399552299, 2.372799104599],
        "q_s of the diamond, path start (0.8, 0) m": [-1.159279480727, 2.318558961455],
    },
    "crs_3dof": {
        "q = 0 (stretched, start point (20, 0, 10) in)": [0.0, 0.0, 0.0],
        "q_s elbow-up, path start (9.5, 0, 5) in": [0.0, -0.519710940414, 2.008377738902],
    },
}


class _Progress:
    """A tqdm bar on stderr for runs longer than a second (none before that, none if quiet)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.bar = None
        self.started = time.perf_counter()

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        if self.bar is None:
            if time.perf_counter() - self.started < 1.0:
                return
            from tqdm import tqdm

            self.bar = tqdm(
                total=total, unit="tick", file=sys.stderr, leave=False, desc="simulating"
            )
        self.bar.n = done
        self.bar.refresh()
        if done >= total:
            self.bar.close()


def _fmt(v: np.ndarray, scale: float = 1.0) -> str:
    return "(" + ", ".join(f"{x * scale:+.4f}" for x in np.asarray(v)) + ")"


def _check(args: argparse.Namespace) -> int:
    if args.states < 1:
        raise robots.InvalidParameter("--states", args.states, "an integer >= 1")
    ok = True
    oracles = {"planar_2link": robots.analytic.planar_2link, "crs_3dof": robots.analytic.crs_3dof}
    for name, oracle in oracles.items():
        robot = robots.load(name)
        print(f"\n## {name}: Pinocchio model vs closed forms ({robot!r})\n")
        for label, q in _THESIS_CONFIGURATIONS[name].items():
            q = np.asarray(q)
            p = robot.ee_position(q)
            inches = f" = {_fmt(p, 1 / INCH)} in" if name == "crs_3dof" else ""
            print(f"- {label}")
            print(f"    tool {_fmt(p)} m{inches}; gravity torque G {_fmt(robot.gravity(q))} N m")
            print(f"    M diagonal {_fmt(np.diag(robot.mass_matrix(q)))} kg m^2")
        rng = np.random.default_rng(args.seed)
        states = [
            (np.asarray(q, float), np.zeros(oracle.n), np.zeros(oracle.n))
            for q in _THESIS_CONFIGURATIONS[name].values()
        ]
        states += random_states(args.states, oracle.n, rng)
        rows = crosscheck(robot, oracle, states)
        print(f"\n| quantity | max abs error over {rows[0].states} states | within {args.tol:g} |")
        print("|---|---|---|")
        for row in rows:
            passed = row.passed(args.tol)
            ok &= passed
            print(f"| {row.description} | {row.max_error:.2e} | {'yes' if passed else 'NO'} |")
    print("\nall quantities agree" if ok else "\nDISAGREEMENT: see the rows marked NO")
    return 0 if ok else 1


_SUMMARY = (
    ("max_penetration", "max penetration", 1e3, "mm"),
    ("max_deviation", "max deviation from the clipped path", 1e3, "mm"),
    ("rms_tracking_error", "RMS tracking error", 1e3, "mm"),
    ("peak_torque", "peak torque", 1.0, "N m"),
    ("peak_torque_path", "peak torque on the path", 1.0, "N m"),
    ("planning_time", "planning time", 1.0, "s"),
    ("simulation_time", "simulation time", 1.0, "s"),
    ("median_tick_time", "median tick time", 1e3, "ms"),
    ("p99_tick_time", "p99 tick time", 1e3, "ms"),
    ("solver_failures", "fallback ticks", 1.0, ""),
    ("plans", "plans (local)", 1.0, ""),
    ("median_plan_time", "median plan time", 1e3, "ms"),
    ("max_plan_age", "oldest plan tracked", 1e3, "ms"),
)


def _run(args: argparse.Namespace) -> int:
    live_only = {
        "--host": args.host,
        "--port": args.port,
        "--serve-for": args.serve_for,
        "--loop": args.loop or None,
    }
    for flag, value in live_only.items():
        if value is not None and not args.meshcat:
            raise robots.InvalidParameter(flag, value, "a live viewer option: add --meshcat")
    if not 1.0 <= args.fps <= 240.0:
        raise robots.InvalidParameter("--fps", args.fps, "keyframes per second in [1, 240]")
    if args.serve_for is not None and not args.serve_for > 0:
        raise robots.InvalidParameter("--serve-for", args.serve_for, "a duration > 0 (s)")
    sc = resolve_scenario(args.name)
    if args.geometry is not None:
        if sc.geometry is None:
            raise robots.InvalidParameter("--geometry", args.geometry, "a cell with geometry")
        sc = replace(sc, geometry=args.geometry)
    progress = _Progress(not args.no_progress and sys.stderr.isatty())
    gains = dict(kp=args.kp, kv=args.kv, dt=args.dt, planner=args.planner, plant=args.plant)
    # Ctrl-C: the partial result is saved below
    result = run(sc, args.method, **gains, progress=progress, on_interrupt="return")
    folder = Path(args.out) / sc.name
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "metrics.json").write_text(
        json.dumps({"metadata": result.metadata, "metrics": result.metrics}, indent=2) + "\n"
    )
    result.save(folder / "trajectory.npz")
    print(
        f"{sc.name} ({sc.description}), method {result.metadata['method']}, "
        f"plant {result.metadata['plant']['plant']}\n"
    )
    print("| figure | value |\n|---|---|")
    for key, label, scale, unit in _SUMMARY:
        if key in result.metrics:  # the planning figures for global runs, the solver's for local
            value = f"{result.metrics[key] * scale:.4g} {unit}".strip()
            print(f"| {label} | {value} |")
    written = [folder / "metrics.json", folder / "trajectory.npz"]
    if result.metadata.get("interrupted"):
        if progress.bar is not None:
            progress.bar.close()
        at = result.metadata["interrupted_at"]
        print(
            f"\ninterrupted at t = {at:.3f} s: the partial result ({len(result.t)} ticks) is "
            f"in {folder / 'trajectory.npz'} and {folder / 'metrics.json'}",
            flush=True,
        )
        return 130
    if not args.no_plot:
        written += save_figures(sc.load_robot(), sc, result, folder)
    playback = Playback(result, scenario=sc, fps=args.fps) if args.html or args.meshcat else None
    if args.html:
        written.append(playback.save_html(folder / "playback.html"))
    print("\nwrote " + ", ".join(str(p) for p in written), flush=True)
    if args.meshcat:
        _serve(playback, args)
    return 0


def _serve(playback: Playback, args: argparse.Namespace) -> None:
    """The live viewer: serve until Ctrl-C, SIGTERM or ``--serve-for``; always stopped."""

    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    server = None
    try:
        server = playback.serve(host=args.host or LOOPBACK, port=args.port, loop=args.loop)
        exposed = "" if server.host == LOOPBACK else f" (listening on {server.host}: exposed)"
        until = f"for {args.serve_for:g} s" if args.serve_for else "until Ctrl-C"
        print(f"meshcat viewer: {server.url}{exposed}; serving {until}", flush=True)
        server.wait(args.serve_for)
    except KeyboardInterrupt:
        pass
    finally:
        if server is not None:
            server.close()
        signal.signal(signal.SIGTERM, previous)
    print("meshcat viewer stopped", flush=True)


def _compare(args: argparse.Namespace) -> int:
    sc = resolve_scenario(args.name)
    sweep = {"auto": None, "yes": True, "no": False}[args.sweep]
    rows, results = compare(
        sc,
        sweep=sweep,
        plant=args.plant,
        progress=lambda label: print(f"running {label} ...", file=sys.stderr),
    )
    written = write_comparison(sc, rows, results, Path(args.out) / sc.name)
    print(markdown_table(sc, rows))
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from controllers.experiments.sweeps import SweepInterrupted, cores, markdown_summary, sweep
    from controllers.experiments.variants import parameter_names

    sc = resolve_scenario(args.name)
    if args.parameters:
        print("\n".join(parameter_names(sc)))
        return 0
    grid = parse_grid(args.grid)
    if not grid and not args.random:
        raise robots.InvalidParameter("--grid", None, "at least one --grid or --random N > 0")
    folder = Path(args.out) / sc.name / "sweep"
    where = (
        "serially"
        if args.workers == 0
        else f"on {args.scheduler}"
        if args.scheduler
        else f"on {args.workers or cores()} local Dask workers"
    )
    sys.stderr.write(f"armguard sweep {sc.name}: {where}, streaming to {folder}\n")
    try:
        rows = sweep(
            sc,
            grid=grid,
            random=args.random,
            seed=args.seed,
            method=args.method,
            workers=args.workers,
            scheduler=args.scheduler,
            out=folder,
            resume=args.resume,
            overwrite=args.overwrite,
            progress=not args.no_progress and sys.stderr.isatty(),
            figures=not args.no_plot,
            frame=False,
        )
    except SweepInterrupted as exc:
        print(f"\n{exc}", flush=True)
        return 130
    definition = json.loads((folder / "sweep.json").read_text())
    print(markdown_summary(rows, definition, max_rows=32))
    print("wrote " + ", ".join(str(folder / f) for f in sorted(p.name for p in folder.iterdir())))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``armguard`` command; returns the process exit code."""
    args = build_parser().parse_args(argv)
    try:
        if args.command == "check":
            return _check(args)
        if args.command == "list":
            return print_methods() if args.methods else print_scenarios()
        if args.command == "compare":
            return _compare(args)
        if args.command == "run":
            return _run(args)
        if args.command == "sweep":
            return _sweep(args)
        if args.command == "falsify":
            return falsify_command(args)
        if args.command == "export":
            sys.stdout.write(scenario_text(resolve_scenario(args.name)))
            return 0
        return print_robots()
    except ArmguardError as exc:
        sys.stderr.write(f"armguard: error: {exc}\n")
        return 2
    except KeyboardInterrupt:  # outside a simulation (which saves its partial result)
        sys.stderr.write("armguard: interrupted\n")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
