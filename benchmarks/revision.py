"""The tick of another revision of armguard, measured beside this one's in one run.

``tick_medians(rev, arms)`` checks ``rev`` out into a git worktree (once, in the system's temporary
folder), then times the single-step controller's tick of that revision and of this tree in
alternating subprocesses pinned to the same core (each records its own closed loop on the arm's
wall case and replays it four times; the median after a warm-up), nine rounds each, so that
machine noise hits both alike. Both sides run this tree's Python environment; only the package
code differs.

Run: .venv/bin/python benchmarks/revision.py REV [--rounds 7,5]  (writes results/revision.md)
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
TREES = Path(tempfile.gettempdir()) / "armguard-revisions"

_REPLAY = r"""
import json, sys, time
import numpy as np
sys.path.insert(0, sys.argv[2])
from common import record, wall_case
from controllers import LocalAvoidance
try:
    from controllers import SingleStepAvoidance
except ImportError:  # before 0.3 it was ReactiveAvoidance
    from controllers import ReactiveAvoidance as SingleStepAvoidance
robot, points, wall, path, q0 = wall_case(sys.argv[1])
def make(cls):
    return cls(robot, obstacles=[wall], points=points, kp=100.0)
ticks = record(robot, make(SingleStepAvoidance), path, q0)
local = sys.argv[3] == "local"
c = make(LocalAvoidance if local else SingleStepAvoidance)
replays, count, warmup = (1, 1200, 200) if local else (4, len(ticks), 500)
times = []
for _ in range(replays):
    c.reset()
    for t, q, v, x, xd, xdd in ticks[:count]:
        started = time.perf_counter()
        c.torque(q, v, x, xd, xdd, t=t, check=False)
        times.append(time.perf_counter() - started)
print(json.dumps(float(np.median(times[warmup:]))))
"""


def worktree(rev: str) -> Path:
    """A checkout of ``rev`` (a commit, tag or branch) in the temporary folder."""
    sha = subprocess.run(
        ["git", "rev-parse", "--short", rev], cwd=ROOT, check=True, capture_output=True, text=True
    ).stdout.strip()
    path = TREES / sha
    if not path.exists():
        TREES.mkdir(exist_ok=True)
        subprocess.run(
            ["git", "worktree", "add", "--detach", str(path), sha],
            cwd=ROOT,
            check=True,
            capture_output=True,
        )
    return path


def _median_tick(tree: Path, arm: str, form: str = "single-step") -> float:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    core = max(os.sched_getaffinity(0))
    out = subprocess.run(
        ["taskset", "-c", str(core), sys.executable, "-c", _REPLAY, arm, str(HERE), form],
        env=env,
        cwd=tree,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return float(json.loads(out.strip().splitlines()[-1]))


def tick_medians(
    rev: str, arms: list[str], form: str = "single-step", rounds: int = 9
) -> dict[str, tuple[list[float], list[float]]]:
    """Per arm: the median tick (s) of every run of ``rev`` and of this tree, interleaved.

    ``form``: ``"single-step"`` (four replays of the whole recording per run) or ``"local"`` (the
    look-ahead form, its first 1,200 ticks once per run). A run is a process: on these machines
    a process now and then runs every phase some 40 % slower throughout, so the caller quotes
    the median of the runs and their best (the run least disturbed) side by side.
    """
    before = worktree(rev)
    out = {}
    for arm in arms:
        old, new = [], []
        for _ in range(rounds):
            old.append(_median_tick(before, arm, form))
            new.append(_median_tick(ROOT, arm, form))
        out[arm] = (old, new)
    return out


def table(rev: str, medians: dict[str, dict[str, tuple[list[float], list[float]]]]) -> str:
    """The before/after table of ``{form: tick_medians(rev, ...)}``, in microseconds."""
    from statistics import median

    lines = [
        f"| form | arm | {rev}, median of runs (us) | this tree | ratio | {rev}, best run (us) "
        "| this tree | ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for form, arms in medians.items():
        for arm, (old, new) in arms.items():
            mo, mn, bo, bn = median(old), median(new), min(old), min(new)
            lines.append(
                f"| {form} | {arm} | {mo * 1e6:.1f} | {mn * 1e6:.1f} | {mn / mo:.3f} | "
                f"{bo * 1e6:.1f} | {bn * 1e6:.1f} | {bn / bo:.3f} |"
            )
    return "\n".join(lines)


def main() -> None:
    """``revision.py REV [--rounds 7,5]``: both forms' ticks at REV and here, to results/."""
    import argparse

    from common import write

    parser = argparse.ArgumentParser(description="the ticks at REV beside this tree's")
    parser.add_argument("rev", help="a commit, tag or branch")
    parser.add_argument("--rounds", default="7,5", help="runs per side: single-step,local (7,5)")
    args = parser.parse_args()
    rounds = dict(zip(("single-step", "local"), map(int, args.rounds.split(",")), strict=True))
    arms = ["planar_2link", "crs_3dof", "panda"]
    medians = {form: tick_medians(args.rev, arms, form, n) for form, n in rounds.items()}
    body = "\n\n".join(
        [
            table(args.rev, medians),
            "Alternating subprocess runs per side, pinned to one core (each the median tick of "
            "its own recorded closed loop on the arm's wall case: four replays for the "
            "single-step form, the first 1,200 ticks of LocalAvoidance with its planner in line "
            "for the look-ahead form). A process now and then runs some 40 % slower "
            "throughout on these machines: the median of the runs and the best run are both "
            "given.",
        ]
    )
    write("revision", f"The ticks at {args.rev} and at this tree", body)


if __name__ == "__main__":
    main()
