"""The cost of a control tick, phase by phase, on four arms.

For each arm (planar_2link, crs_3dof, ur5, panda with its fingers locked) one real scenario: the
tool's circle crosses a wall, so the wall rows switch on and off (benchmarks/common.py: tool
only on the thesis arms, tool and three links, 4 rows, on UR5 and Panda; torque limits on). The
closed loop is recorded once; fresh controllers then replay the recorded states tick by tick,
which reproduces the same QPs and warm starts without timing the plant. The arms are
interleaved in blocks of 250 ticks, so machine noise hits every case alike; the first 500 ticks
of each are warm-up and are not counted.

- ``SingleStepAvoidance`` (the single-step form, the form pink and mink have): its phases as the
  controller times them (``phase_times``: kinematics and Jacobians, distances and rows, QP data,
  OSQP update, OSQP solve as Python sees it (the unconstrained optimum's step on the ticks it
  answers, OSQP then not called: update 0); OSQP's own solve timer beside it; the rest:
  acceptance, torque, diagnostics), the whole tick without and with input validation, and the
  bare Pinocchio work of the tick for reference.
- ``LocalAvoidance`` (the look-ahead form at two rates, ``planner="worker"``: a plan over 16
  knots 6 ms apart every 10 ticks in a worker process, the single-step QP tracking it every
  tick): the loop's own call (the wait for a due plan, when the worker is slower than the
  replay, is not counted: on a robot the loop does not wait), the planner's time per plan, and
  beside them ``HorizonAvoidance`` (the same look-ahead QP solved in every call, 0.1's
  ``LocalAvoidance``), all in one run.

Run: .venv/bin/python benchmarks/tick.py [--before REV]  (writes results/tick.md; with
``--before``, the single-step tick of revision REV beside this tree's, benchmarks/revision.py)
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin
from common import CASE_POINTS, Replay, median, percentile, record, wall_case, write

from controllers import LocalAvoidance, SingleStepAvoidance, SingleStepSettings
from controllers.online.horizon.qp import HorizonAvoidance

ARMS = ("planar_2link", "crs_3dof", "ur5", "panda")
KP = 100.0
WARMUP, BLOCK = 500, 250


def _single_step(robot, points, wall, observer: bool = True):
    settings = None if observer else SingleStepSettings(disturbance_bandwidth=0.0)
    return SingleStepAvoidance(robot, obstacles=[wall], points=points, kp=KP, settings=settings)


def _local(robot, points, wall):
    return LocalAvoidance(robot, obstacles=[wall], points=points, kp=KP, planner="worker")


def _horizon(robot, points, wall):
    return HorizonAvoidance(robot, obstacles=[wall], points=points, kp=KP)


def _pinocchio_only(robot, frames):
    """The tick's Pinocchio calls alone (kinematics with the Jacobians and their time
    derivative, frame placements, CRBA, NLE), per state, as SingleStepAvoidance makes them."""
    model, data = robot.model, robot.model.createData()
    ids = [model.getFrameId(f) for f in frames]
    oMf = data.oMf

    def tick(q, v):
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        pin.updateFramePlacements(model, data)
        for fid in ids:
            _ = oMf[fid].translation  # the access is part of the cost
        _ = data.J, data.dJ
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, v)

    return tick


def _before_after(rev: str) -> list[str]:
    """Both forms' ticks at ``rev`` and at this tree, side by side (benchmarks/revision.py)."""
    from revision import tick_medians

    lines = [
        f"## Before and after: the ticks at {rev} and at this tree",
        "",
        "| form | arm | before, median of runs (us) | after | ratio | before, best run (us) "
        "| after | ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for form, rounds in (("single-step", 9), ("local", 5)):
        for arm, (old, new) in tick_medians(rev, list(ARMS), form, rounds).items():
            mo, mn, bo, bn = median(old), median(new), min(old), min(new)
            lines.append(
                f"| {form} | {arm} | {mo * 1e6:.1f} | {mn * 1e6:.1f} | {mn / mo:.3f} | "
                f"{bo * 1e6:.1f} | {bn * 1e6:.1f} | {bn / bo:.3f} |"
            )
    lines += [
        "",
        "Alternating subprocess runs per side, pinned to one core, in one run of this "
        "script: nine for the single-step form (each run the median of four replays of its "
        "own recorded closed loop), five for the look-ahead form (its first 1,200 ticks of "
        "LocalAvoidance as each revision has it: at 0.1 the look-ahead QP solved in every "
        "call; from 0.2 two rates with the planner inline, so one call in ten also plans and "
        "the median is the tracking tick's). "
        "A process now and then runs some 40 % slower throughout on these machines, so "
        "the median of the runs and the best run are both given.",
    ]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", metavar="REV", help="also time the single-step tick at REV")
    args = parser.parse_args()
    cases = {}
    for arm in ARMS:
        robot, points, wall, path, q0 = wall_case(arm)
        ticks = record(robot, _single_step(robot, points, wall), path, q0)
        cases[arm] = (robot, points, wall, ticks)
        print(f"{arm}: recorded {len(ticks)} ticks", flush=True)
    replays = {}
    for arm, (robot, points, wall, ticks) in cases.items():
        n = len(ticks)
        for key, check in (("single-step", False), ("single-step+check", True)):
            replays[(arm, key)] = Replay(
                _single_step(robot, points, wall), ticks, check=check, warmup=WARMUP, count=2 * n
            )
        replays[(arm, "single-step-no-observer")] = Replay(
            _single_step(robot, points, wall, observer=False), ticks, warmup=WARMUP, count=2 * n
        )
        replays[(arm, "local")] = Replay(
            _local(robot, points, wall), ticks, warmup=WARMUP, count=2 * n
        )
        replays[(arm, "horizon")] = Replay(_horizon(robot, points, wall), ticks, warmup=100)
    pin_times = {arm: [] for arm in ARMS}
    pin_ticks = {}
    for arm, (robot, *_rest) in cases.items():
        frames = [f for f, _ in CASE_POINTS[arm]] + [robot.ee_frame]
        pin_ticks[arm] = _pinocchio_only(robot, list(dict.fromkeys(frames)))
    r = 0
    while not all(rep.done for rep in replays.values()):
        for key, rep in replays.items():  # interleaved: a block of every case in turn
            if not rep.done:
                rep.block(BLOCK if key[1] != "horizon" else BLOCK // 5)  # horizon: ~30x slower
        for arm in ARMS:
            tick, ticks = pin_ticks[arm], cases[arm][3]
            for _t, q, v, *_ in ticks[(r * BLOCK) % len(ticks) :][:BLOCK]:
                started = time.perf_counter()
                tick(q, v)
                pin_times[arm].append(time.perf_counter() - started)
        r += 1
    us = 1e6
    phase_names = SingleStepAvoidance.PHASES
    head = (
        "| arm | nv | rows | "
        + " | ".join(phase_names)
        + " | OSQP's own solve | tick median | tick p99 | with input checks | "
        "without the disturbance observer | Pinocchio alone | ticks |"
    )
    lines = [head, "|" + "---|" * (len(phase_names) + 10)]
    for arm in ARMS:
        rep, chk = replays[(arm, "single-step")], replays[(arm, "single-step+check")]
        blind = replays[(arm, "single-step-no-observer")]
        phases = np.median(np.array(rep.phases), axis=0) * us
        robot = cases[arm][0]
        lines.append(
            f"| {arm} | {robot.nv} | {len(CASE_POINTS[arm])} | "
            + " | ".join(f"{p:.1f}" for p in phases)
            + f" | {median(rep.osqp) * us:.1f} | **{median(rep.times) * us:.1f}** | "
            f"{percentile(rep.times, 99) * us:.1f} | {median(chk.times) * us:.1f} | "
            f"{median(blind.times) * us:.1f} | {median(pin_times[arm]) * us:.1f} | "
            f"{len(rep.times)} |"
        )
    local_lines = [
        "| arm | tick median (us) | p99 | max | ratio to the single-step tick | plan median / "
        "p99 (ms) | HorizonAvoidance: QP variables x rows | its tick median (us) | p99 | "
        "ratio of the medians, horizon / two-rate | ticks |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for arm in ARMS:
        rep, hz = replays[(arm, "local")], replays[(arm, "horizon")]
        c = hz.c
        single_step = median(replays[(arm, "single-step")].times)
        plan = np.array(rep.plan_times) * 1e3
        local_lines.append(
            f"| {arm} | **{median(rep.times) * us:.0f}** | {percentile(rep.times, 99) * us:.0f} | "
            f"{max(rep.times) * us:.0f} | {median(rep.times) / single_step:.2f}x | "
            f"{np.median(plan):.2f} / {np.percentile(plan, 99):.2f} | {c.nx} x {c.n_rows} | "
            f"{median(hz.times) * us:.0f} | {percentile(hz.times, 99) * us:.0f} | "
            f"{median(hz.times) / median(rep.times):.1f}x | {len(rep.times)} |"
        )
    for arm in ARMS:
        replays[(arm, "local")].c.close()
    body = "\n".join(
        [
            "## SingleStepAvoidance (single step), microseconds per tick, medians",
            "",
            *lines,
            "",
            "Phases are the controller's own timers (medians of each phase, so they need not add "
            "up to the tick's median). `kinematics`: the Pinocchio pass and every point's "
            "Jacobian, velocity and acceleration from it; `distances`: the pair terms and row "
            "bounds; `qp_build`: cost, torque and joint rows, the constraint matrix (these three "
            "are compiled kernels, controllers/online/single_step/kernels.py); `torque`: "
            "acceptance, "
            "tau = M a + h, diagnostics. 'With input checks': the same tick through "
            "`torque(..., check=True)` (shapes, NaN). 'Without the disturbance observer': "
            "`disturbance_bandwidth = 0` (the observer is on by default: its update is a "
            "symmetric M, one product and a filter step per tick). 'Pinocchio alone': the "
            "tick's Pinocchio calls without any of armguard's code.",
            "",
            "## LocalAvoidance: a plan beside the loop, the single-step QP tracking it",
            "",
            *local_lines,
            "",
            "The two-rate tick is the loop's call: the plan's sampling, the tracking law and the "
            "single-step QP, and on every tenth tick a request to the worker and the plan "
            "taken from it. The worker plans on the other core while the replays run; a plan "
            "is the look-ahead QP (16 knots, 96 ms) from the state predicted 10 ticks on. "
            "HorizonAvoidance solves that QP in every call.",
            "",
            *(_before_after(args.before) if args.before else []),
        ]
    )
    write("tick", "The cost of a control tick", body)


if __name__ == "__main__":
    main()
