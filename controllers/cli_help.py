"""The ``armguard`` command's help texts, in plain text: what it is, and examples per command.

:func:`subcommand` adds a subcommand whose ``--help`` says what it does and ends with examples.
"""

from __future__ import annotations

import argparse

__all__ = ["DESCRIPTION", "EXAMPLES", "subcommand"]

DESCRIPTION = """\
armguard: collision avoidance for robot arms on Pinocchio.

Run the thesis's scenarios and armguard's own with the global (off-line) and local (on-line)
methods, compare them, play them back in meshcat and sweep their parameters. Units are SI
(m, rad, N m). Errors are one line on stderr and exit code 2; Ctrl-C exits 130.

examples:
  armguard check
  armguard list
  armguard run fig4_7 --html
  armguard run fig4_8 --help
"""

EXAMPLES = {
    "check": """\
examples:
  armguard check                    # 200 seeded random states per arm, tolerance 1e-9
  armguard check --states 1000 --seed 3
""",
    "robots": """\
examples:
  armguard robots                   # every name robots.load() takes
""",
    "list": """\
examples:
  armguard list                     # every registered scenario, one line each
  armguard list --methods           # every method, the baselines marked
""",
    "run": """\
examples:
  armguard run fig4_7                               # the scenario's own method, figures in out/
  armguard run fig4_8 --method single-step --no-plot   # the single-step QP, no figures
  armguard run panda_wall --method local --plant mismatch --html
  armguard run panda_table --geometry capsules      # the arm's bodies as capsules (a fast tick)
  armguard run fig4_12 --meshcat --loop             # a live viewer on 127.0.0.1 until Ctrl-C
  armguard run cell.toml --html                     # a scenario file (armguard export)
""",
    "compare": """\
examples:
  armguard compare fig4_7                   # with the thesis law's step-size sweep
  armguard compare fig4_12 --plant mismatch # every pipeline, exact and mismatched plant
  armguard compare cell.toml                # a scenario file
""",
    "sweep": """\
examples:
  armguard sweep fig4_8 --grid kp=35,95,200 --grid dt=0.001,0.002
  armguard sweep fig4_7 --random 50 --seed 1 --method single-step --workers 2
  armguard sweep fig4_7 --random 50 --seed 1 --resume   # run only what is missing
  armguard sweep fig4_8 --parameters                    # what a grid may set
  armguard sweep cell.toml --grid kp=50,100             # a scenario file
""",
    "falsify": """\
examples:
  armguard falsify fig4_7 --method thesis-local --budget 200   # finds the 10 ms law going in
  armguard falsify fig4_7 --method local --budget 2000 --workers 2 --out out/falsify
  armguard falsify panda_wall --plant mismatch --budget 500 --resume --out out/fz
  armguard run out/falsify/worst_1.toml                          # replay the worst case
""",
    "export": """\
examples:
  armguard export panda_table > cell.toml   # edit it: obstacles, path, gains, method...
  armguard run cell.toml                    # the same run as armguard run panda_table
""",
}


def subcommand(sub: argparse._SubParsersAction, name: str, summary: str) -> argparse.ArgumentParser:
    """The subcommand ``name``: ``summary`` in the command list and its help, then examples."""
    return sub.add_parser(
        name,
        help=summary,
        description=summary[0].upper() + summary[1:] + ".",
        epilog=EXAMPLES[name],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
