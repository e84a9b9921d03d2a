"""The ``armguard`` command: check, robots, list, run, compare, sweep, falsify, export.

Each subcommand's ``--help`` says what it does and ends with examples
(:mod:`controllers.cli_help`); ``docs/getting-started.md`` has the table. Errors are one line on
stderr and exit code 2; Ctrl-C during ``run`` saves the partial result and exits 130, during
``sweep`` keeps every finished variant and exits 130.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from argparse import RawDescriptionHelpFormatter
from collections.abc import Sequence
from dataclasses import replace
from importlib import metadata
from pathlib import Path

import numpy as np

import robots
from controllers.cli_help import DESCRIPTION, subcommand
from controllers.experiments.catalogue import print_methods, print_robots, print_scenarios
from controllers.experiments.compare import compare, markdown_table, write_comparison
from controllers.experiments.falsify_cli import add_falsify, falsify_command
from controllers.experiments.methods import method_names
from controllers.experiments.runner import run
from controllers.experiments.scenario_files import resolve_scenario, scenario_text
from controllers.plants import PLANTS
from controllers.viz.playback import Playback
from controllers.viz.plots import save_figures
from controllers.viz.viewer_server import LOOPBACK
from robots.analytic import INCH
from robots.crosscheck import crosscheck, random_states
from robots.errors import ArmguardError

__all__ = ["main"]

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


_NAME = "scenario name (armguard list) or scenario file (.toml; armguard export)"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit code 2, no usage dump
        sys.stderr.write(f"armguard: error: {message}\n")
        raise SystemExit(2)


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="armguard", description=DESCRIPTION, formatter_class=RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--version", action="version", version=f"armguard {metadata.version('armguard')}"
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_check(sub)
    subcommand(sub, "robots", "list the robots robots.load() offers")
    listing = subcommand(sub, "list", "list the registered scenarios (or the methods)")
    listing.add_argument(
        "--methods", action="store_true", help="the methods instead, the baselines marked"
    )
    _add_run(sub)
    _add_compare(sub)
    _add_sweep(sub)
    add_falsify(sub, _NAME)
    export = subcommand(sub, "export", "write a scenario as a scenario file (TOML) on stdout")
    export.add_argument("name", help=_NAME)
    return parser


def _add_check(sub: argparse._SubParsersAction) -> None:
    check = subcommand(sub, "check", "cross-check the thesis arms against closed forms")
    check.add_argument("--states", type=int, default=200, help="random states per arm (200)")
    check.add_argument("--seed", type=int, default=0, help="random seed (0)")
    check.add_argument("--tol", type=float, default=1e-9, help="pass tolerance (1e-9)")


def _add_run(sub: argparse._SubParsersAction) -> None:
    run = subcommand(sub, "run", "run a scenario and report its figures")
    run.add_argument("name", help=_NAME)
    run.add_argument("--method", choices=method_names(), help="default: the scenario's")
    run.add_argument("--kp", type=float, help="position gain (1/s^2)")
    run.add_argument("--kv", type=float, help="velocity gain (1/s); default 2 sqrt(kp)")
    run.add_argument("--dt", type=float, help="control period (s)")
    run.add_argument(
        "--planner",
        choices=("inline", "worker"),
        default="inline",
        help="where --method local makes its plans: in the loop's call (inline, the default) "
        "or in a worker process (the same run; tick times of the loop's own call)",
    )
    plants = "the controller's model (exact); 20 %% heavier, 0.5 N m s/rad joint damping, state"
    plants += " a tick late (mismatch); that and 0.5 kg at the tool (payload); MuJoCo (mujoco)"
    run.add_argument("--plant", choices=PLANTS, default="exact", help="the arm: " + plants)
    run.add_argument("--out", default="out", help="output folder (out/)")
    run.add_argument("--no-plot", action="store_true", help="do not write the PNG figures")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument(
        "--html",
        action="store_true",
        help="write playback.html: the run in meshcat, one file that plays offline",
    )
    run.add_argument(
        "--meshcat", action="store_true", help="play the run in a live meshcat viewer until Ctrl-C"
    )
    run.add_argument(
        "--host",
        help="address the live viewer listens on (default 127.0.0.1, "
        "loopback only; 0.0.0.0 exposes it to the network)",
    )
    run.add_argument("--port", type=int, help="HTTP port of the live viewer (default 7000+)")
    run.add_argument("--loop", action="store_true", help="repeat the live animation forever")
    run.add_argument(
        "--serve-for",
        type=float,
        metavar="S",
        help="stop the live viewer after S seconds (default: at Ctrl-C)",
    )
    run.add_argument(
        "--fps", type=float, default=30.0, help="playback keyframes per simulated second (30)"
    )
    run.add_argument(
        "--geometry",
        choices=("collision", "capsules"),
        help="a cell's robot geometry: its hulls or its bodies' capsules (default: the cell's)",
    )


def _add_compare(sub: argparse._SubParsersAction) -> None:
    cmp = subcommand(sub, "compare", "the thesis's pipelines and armguard's side by side")
    cmp.add_argument("name", help=_NAME)
    cmp.add_argument("--out", default="out", help="output folder (out/)")
    cmp.add_argument(
        "--sweep",
        choices=("auto", "yes", "no"),
        default="auto",
        help="the thesis law's step-size sweep (auto: for the planar circle)",
    )
    cmp.add_argument(
        "--plant",
        choices=[p for p in PLANTS if p != "exact"],
        help="also run every pipeline on this plant, beside the exact model's runs",
    )


def _add_sweep(sub: argparse._SubParsersAction) -> None:
    swp = subcommand(sub, "sweep", "many variants of a scenario, in parallel on Dask")
    swp.add_argument("name", help=_NAME)
    swp.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="PARAM=V1,V2",
        help="a swept parameter and its values (repeat for a product)",
    )
    swp.add_argument(
        "--random",
        type=int,
        default=0,
        metavar="N",
        help="N seeded random layouts (wall, path centre, start state)",
    )
    swp.add_argument("--seed", type=int, default=0, help="seed of the random layouts (0)")
    swp.add_argument("--method", choices=method_names(), help="default: the scenario's")
    swp.add_argument(
        "--workers",
        type=int,
        metavar="K",
        help="local worker processes (default one per core; 0: serial, no Dask)",
    )
    swp.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="an existing Dask scheduler, tcp://host:port, instead of a local one",
    )
    swp.add_argument("--out", default="out", help="output folder (out/): out/NAME/sweep/")
    swp.add_argument("--resume", action="store_true", help="skip the variants already done")
    swp.add_argument("--overwrite", action="store_true", help="discard earlier results")
    swp.add_argument("--no-progress", action="store_true", help="no progress bar")
    swp.add_argument("--no-plot", action="store_true", help="do not write sweep.png")
    swp.add_argument(
        "--parameters", action="store_true", help="list the parameters a grid may set, and exit"
    )


def parse_grid(items: Sequence[str]) -> dict[str, list]:
    """``["kp=35,95", "method=local,reactive"]`` as ``{"kp": [35, 95], "method": [...]}``.

    Values are ints, floats, ``true``/``false``, or else strings.
    """
    grid: dict[str, list] = {}
    for item in items:
        name, sep, values = item.partition("=")
        name = name.strip()
        if not sep or not name or not values.strip():
            raise robots.InvalidParameter("--grid", item, "PARAM=V1,V2,... (e.g. kp=35,95,200)")
        if name in grid:
            raise robots.InvalidParameter("--grid", item, f"{name} given once")
        grid[name] = [_grid_value(v.strip()) for v in values.split(",")]
    return grid


def _grid_value(text: str) -> int | float | bool | str:
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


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
    args = _build_parser().parse_args(argv)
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
