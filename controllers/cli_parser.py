"""The ``armguard`` command's parser: its subcommands, their options and ``--help`` texts.

:func:`build_parser` makes the one :class:`argparse.ArgumentParser` whose errors are one line
on stderr with exit code 2 (no usage dump); :func:`parse_grid` reads ``armguard sweep``'s
``--grid PARAM=V1,V2`` items. What each subcommand does is in :mod:`controllers.cli`; the
help texts and their examples are in :mod:`controllers.cli_help`.
"""

from __future__ import annotations

import argparse
import sys
from argparse import RawDescriptionHelpFormatter
from collections.abc import Sequence
from importlib import metadata

import robots
from controllers.cli_help import DESCRIPTION, subcommand
from controllers.experiments.falsify_cli import add_falsify
from controllers.experiments.methods import canonical_method, method_names
from controllers.plants import PLANTS

__all__ = ["build_parser", "parse_grid"]

_NAME = "scenario name (armguard list) or scenario file (.toml; armguard export)"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit code 2, no usage dump
        sys.stderr.write(f"armguard: error: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """The ``armguard`` command's parser, every subcommand on it."""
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
    run.add_argument(
        "--method", type=canonical_method, choices=method_names(), help="default: the scenario's"
    )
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
    swp.add_argument(
        "--method", type=canonical_method, choices=method_names(), help="default: the scenario's"
    )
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
    """``["kp=35,95", "method=local,single-step"]`` as ``{"kp": [35, 95], "method": [...]}``.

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
