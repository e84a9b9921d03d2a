"""What armguard offers, one line each: the robots, the scenarios, the methods (the CLI's lists).

``armguard robots``, ``armguard list`` and ``armguard list --methods`` print these; each
function returns the command's exit code.
"""

from __future__ import annotations

import robots
from controllers import scenarios
from controllers.experiments.methods import method, method_names

__all__ = ["print_methods", "print_robots", "print_scenarios"]


def print_robots() -> int:
    """Every name :func:`robots.load` takes, its tool frame and what it is."""
    for name in robots.available():
        e = robots.entry(name)
        print(f"{name:28s} tool frame {e.ee_frame:20s} {e.description}")
    return 0


def print_scenarios() -> int:
    """Every registered scenario: its robot, method, gains, duration and obstacles."""
    names = scenarios.names()
    width = max(len(n) for n in names)
    for name in names:
        sc = scenarios.get(name)
        kv = "2 sqrt(Kp)" if sc.kv is None else f"{sc.kv:g}"
        obstacles = ", ".join(w.name for w in sc.walls)
        gains = f"Kp {sc.kp:g} Kv {kv}"
        print(
            f"{name:{width}s}  {sc.robot:12s}  {sc.method:15s}  {gains:20s}  "
            f"{sc.duration:6.2f} s  {obstacles}"
        )
    return 0


def print_methods() -> int:
    """Every method ``--method`` takes: its kind, whether it is a baseline, what it does."""
    names = method_names()
    width = max(len(n) for n in names)
    for name in names:
        m = method(name)
        role = "baseline" if m.baseline else ""
        print(f"{name:{width}s}  {m.kind:7s}  {role:8s}  {m.description}")
    return 0
