"""``armguard falsify``: the adversarial search of :mod:`~controllers.experiments.falsify`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from controllers.cli_help import subcommand
from controllers.experiments.falsify import falsify, summary
from controllers.experiments.methods import canonical_method, method_names
from controllers.experiments.scenario_files import resolve_scenario
from controllers.plants import PLANTS

__all__ = ["add_falsify", "falsify_command"]


def add_falsify(sub: argparse._SubParsersAction, name_help: str) -> None:
    """The ``falsify`` subcommand's arguments."""
    fz = subcommand(sub, "falsify", "search for fast starts from which a method goes in")
    fz.add_argument("name", help=name_help)
    fz.add_argument(
        "--method", type=canonical_method, choices=method_names(), help="default: the scenario's"
    )
    fz.add_argument("--budget", type=int, default=200, help="cases to evaluate (200)")
    fz.add_argument("--seed", type=int, default=0, help="the search's seed (0)")
    fz.add_argument("--plant", choices=list(PLANTS), help="the plant (default: the model)")
    fz.add_argument("--workers", type=int, default=0, help="Dask worker processes (0: serial)")
    fz.add_argument("--keep", type=int, default=5, help="worst cases written (5)")
    fz.add_argument("--out", default="out", help="output folder (out/): out/NAME/falsify/")
    fz.add_argument("--resume", action="store_true", help="replay the log and go on")
    fz.add_argument("--no-progress", action="store_true", help="no progress bar")


def falsify_command(args: argparse.Namespace) -> int:
    """Run the search; print its summary and the files written. Exit 1 if a case went in."""
    sc = resolve_scenario(args.name)
    out = Path(args.out) if args.out.endswith("falsify") else Path(args.out) / sc.name / "falsify"
    plant = None if args.plant in (None, "exact") else args.plant
    result = falsify(
        sc,
        args.method,
        budget=args.budget,
        seed=args.seed,
        out=out,
        resume=args.resume,
        workers=args.workers,
        plant=plant,
        keep=args.keep,
        progress=not args.no_progress and sys.stderr.isatty(),
    )
    method = args.method or sc.method
    print(summary(result, sc.name, method, plant))
    if result.files:
        replay = f" --plant {plant}" if plant else ""
        print(f"replay: armguard run {result.files[0]}{replay}")
        print("wrote " + ", ".join(str(p) for p in [out / "falsify.md", *result.files]))
    return 1 if result.penetrating else 0
