"""A wall-clock 1 kHz loop: the controllers against a plant in another process, deadlines kept.

The loop (this process) keeps the clock, as a robot's 1 kHz interface does: at every
millisecond deadline it takes the plant's newest state, calls the controller and sends the
command. A command sent after the next deadline is a **missed deadline** (a Franka Panda drops
the connection). The plant (Pinocchio's ABA, RK4, the scenario's arm) runs in its own process,
spawned (not forked): it waits for a command, steps the arm one millisecond and sends the new
state, long before the next deadline. Because it waits for each command, a late command
changes when the plant steps, not how: the run's tracking figures are the simulated run's
(they are checked against them), and the missed deadlines count what a robot would have seen.

How the three processes share the machine's two cores (what a robot PC does with its control
core): the loop and the plant on core 1, the loop waiting for its deadlines without sleeping
and the plant on the real-time FIFO scheduler (where the system allows it; the results say),
so that a command wakes it at once on a core that is awake; LocalAvoidance's planner worker
(``planner="realtime"``: the loop never waits for it) alone on core 0 at niceness +10. On these
virtual machines a core that idles wakes late now and then, by up to a few milliseconds (a
sleeping loop, or a plant that waits on an idle core, misses deadlines for it: measured, 12-17
misses in 12,000 ticks even for a 5 us controller), and a process that sleeps runs its next
call cold. Nothing else was started; the load average before the run is in the results. The
cyclic garbage collector is off during a run (``gc.freeze``; the tick makes no cycles), as in
any real-time loop in Python. Before the clock starts the controller makes 50 calls at the
start state, is reset (compiled code loaded, its pages its own) and reads the first state,
as a robot program does before it starts its loop.

Reported per controller and scenario: the loop's call time (median, p99, p99.9, max), missed
deadlines per 10,000 ticks, the planner's rate (plans a second), the plans' delay (request to
arrival) and age in use, and the run's tracking figures from the plant's states (max deviation
from the wall-clipped reference, penetration), beside the simulated (deterministic) run's.

Run: .venv/bin/python benchmarks/realtime.py [--runs 4] [--quick]   (writes results/realtime.md)
"""

from __future__ import annotations

import argparse
import gc
import multiprocessing as mp
import os
import time

import numpy as np
import pinocchio as pin
from common import median, percentile, write

from controllers import run, scenarios
from controllers.experiments.methods import ApproachThenTrack, RunSetup, method, start_configuration
from controllers.experiments.metrics import compute_metrics
from controllers.simulation import SimulationResult
from robots import load

PIN = True  # the loop and the plant on core 1, the planner on core 0 (--no-pin: not)


# ---------------------------------------------------------------------------------- the plant
def _rk4(model, data, q, v, tau, h):
    def f(qq, vv):
        return vv, pin.aba(model, data, qq, vv, tau).copy()

    k1q, k1v = f(q, v)
    k2q, k2v = f(pin.integrate(model, q, 0.5 * h * k1q), v + 0.5 * h * k1v)
    k3q, k3v = f(pin.integrate(model, q, 0.5 * h * k2q), v + 0.5 * h * k2v)
    k4q, k4v = f(pin.integrate(model, q, h * k3q), v + h * k3v)
    dq = h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
    return pin.integrate(model, q, dq), v + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)


def _fifo(priority: int) -> bool:
    """This process on the real-time FIFO scheduler at ``priority``, if allowed."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError, AttributeError):
        return False
    return True


def _plant(arm: str, q0, dt: float, ticks: int, conn) -> None:
    """The plant process: a command in, the arm stepped one period, its state out.

    On the real-time FIFO scheduler where allowed, so that a command wakes it at once; it
    allocates nothing as it runs and its garbage collector is off (on the FIFO scheduler a
    collection would hold the loop's core).
    """
    fifo = _fifo(81)
    robot = load(arm)
    model, data = robot.model, robot.model.createData()
    q, v = np.array(q0, dtype=float), np.zeros(model.nv)
    states = np.zeros((ticks + 1, model.nq))
    states[0] = q
    gc.collect()
    gc.disable()
    k = 0
    conn.send_bytes(np.concatenate([[k, 0.0], q, v]).tobytes())
    while True:
        msg = conn.recv_bytes()
        if msg == b"done":
            break
        tau = np.frombuffer(msg, dtype=float)
        q, v = _rk4(model, data, q, v, tau, dt)
        k += 1
        states[min(k, ticks)] = q
        conn.send_bytes(np.concatenate([[k, k * dt], q, v]).tobytes())
    conn.send((states[:ticks], fifo))
    conn.close()


# ---------------------------------------------------------------------------------- the loop
def _policy(kind: str, robot, sc):
    """The policy ``controllers.run`` would build for method ``kind`` (the registry's own), its
    planner in real time; or the gravity floor. Returns ``(policy, controller)``."""
    if kind == "gravity":
        ctl = _Gravity(robot)
        return ApproachThenTrack(ctl, start_configuration(robot, sc), 0.5 * sc.hold), ctl
    m = method(kind)
    settings = sc.settings_for(m.settings)
    setup = RunSetup(
        sc, robot, kind, sc.kp, sc.kv, sc.dt, settings, None, sc.update_step, "realtime"
    )
    policy = m.build(setup).policy
    return policy, policy.controller


def stalls(seconds: float, gap: float = 5e-4) -> tuple[int, float]:
    """The machine's own stops: a bare loop reading the clock on this core for ``seconds``.

    Returns how many times two reads were more than ``gap`` (s) apart and the longest gap (s):
    what no controller can avoid on this machine.
    """
    count, longest = 0, 0.0
    last = start = time.perf_counter()
    while last - start < seconds:
        now = time.perf_counter()
        if now - last > gap:
            count += 1
            longest = max(longest, now - last)
        last = now
    return count, longest


def _busy(seconds: float) -> None:
    """Keep this core computing for ``seconds`` (as a planner does)."""
    end = time.perf_counter() + seconds
    a = np.random.default_rng(0).random((300, 300))
    while time.perf_counter() < end:
        a @ a


def stalls_beside_a_busy_core(seconds: float) -> tuple[int, float]:
    """:func:`stalls` on core 1 while another process computes on core 0."""
    busy = mp.get_context("spawn").Process(target=_busy, args=(seconds + 3.0,), daemon=True)
    busy.start()
    os.sched_setaffinity(busy.pid, {0})
    time.sleep(2.0)  # it is up and computing
    out = stalls(seconds)
    busy.join()
    return out


class _Gravity:
    """The harness's floor: gravity compensation (one RNEA), a controller that costs nothing."""

    def __init__(self, robot) -> None:
        self.diagnostics = {"status": 0}
        self.model, self.data = robot.model, robot.model.createData()
        self.zero = np.zeros(robot.nv)

    def torque(self, q, v, *args, **kwargs):
        return pin.rnea(self.model, self.data, q, self.zero, self.zero)

    def reset(self) -> None:
        pass


def loop(kind: str, name: str) -> dict:
    """One scenario run of ``kind`` (local, single-step or horizon) against the wall clock."""
    sc = scenarios.get(name)
    robot = sc.load_robot()
    ticks = round(sc.duration / sc.dt) + 1
    q0 = np.array(robot.q0 if sc.q0 is None else sc.q0, dtype=float)
    spawn = mp.get_context("spawn")  # not forked: the loop's pages stay its own (no copy on write)
    ours, theirs = spawn.Pipe()
    plant = spawn.Process(target=_plant, args=(sc.robot, q0, sc.dt, ticks, theirs), daemon=True)
    plant.start()
    policy, ctl = _policy(kind, robot, sc)
    if PIN:
        os.sched_setaffinity(plant.pid, {1})
        if kind == "local":
            os.sched_setaffinity(ctl.runner.pid, {0})
    while not ours.poll(0):  # the plant is up (its first state in); the loop never idles
        pass
    for k in range(50):  # warm: compiled code loaded, the pages the tick writes its own
        policy(k * sc.dt, q0, np.zeros(robot.nv))
    ctl.reset()
    gc.collect()
    gc.freeze()  # a real-time loop in Python: no cyclic collection in the loop (nothing to free)
    gc.disable()
    policy(0.0, q0, np.zeros(robot.nv))  # the first state, read before the loop starts
    try:
        out = _serve_plant(kind, policy, ctl, ours, robot, ticks, sc.dt)
    finally:
        gc.enable()
        gc.unfreeze()
    calls, ages, delays, plans, levels, misses, late = out
    states, fifo = ours.recv()
    plant.join()
    if kind == "local":
        ctl.close()
    return dict(
        calls=np.array(calls),
        misses=len(misses),
        missed=misses,
        late=late,
        fifo=fifo,
        ticks=ticks,
        ages=np.array(ages),
        delays=np.array(delays),
        plans=plans[-1] if plans else 0,
        fallbacks=int(np.sum(np.array(levels) > 0)),
        figures=_figures(robot, sc, states),
    )


def _serve_plant(kind: str, policy, ctl, conn, robot, ticks: int, dt: float) -> tuple:
    """The loop: at every deadline the newest state, the controller's call, the command back.

    It never sleeps (a sleeping process wakes late on these machines, and a cold one runs its
    first call slowly): it waits for each deadline, and for the plant's state, by polling.
    Returns the call times, plan ages, delays and counts, levels, missed deadlines (a command
    sent after the next deadline) and late states (the plant's state not in at the deadline).
    """
    calls, ages, delays, plans, levels = [], [], [], [], []
    misses, late = [], 0
    nq, nv = robot.model.nq, robot.model.nv
    start = time.perf_counter() + 1e-3
    for k in range(ticks):
        deadline = start + k * dt
        while time.perf_counter() < deadline:
            pass
        if not conn.poll(0):
            late += 1
            while not conn.poll(0):
                pass
        msg = np.frombuffer(conn.recv_bytes(), dtype=float)
        t = float(msg[1])
        q, v = msg[2 : 2 + nq].copy(), msg[2 + nq : 2 + nq + nv].copy()
        started = time.perf_counter()
        tau = policy(t, q, v)
        calls.append(time.perf_counter() - started)
        conn.send_bytes(tau.tobytes())
        if time.perf_counter() > deadline + dt:
            misses.append((k, started - deadline, calls[-1]))
        d = ctl.diagnostics
        levels.append(d["status"])
        if kind == "local":
            ages.append(d["plan_age"])
            delays.append(d["plan_delay"])
            plans.append(d["plans"])
    conn.recv_bytes()  # the state after the last command
    conn.send_bytes(b"done")
    return calls, ages, delays, plans, levels, misses, late


def _figures(robot, sc, states: np.ndarray) -> dict:
    """Max deviation and penetration (m) of the plant's recorded configurations."""
    t = np.arange(len(states)) * sc.dt
    ee = np.array([robot.ee_position(q) for q in states])
    zero = np.zeros_like(states)
    result = SimulationResult(t, states, zero, zero, ee, ee.copy())
    return compute_metrics(
        robot, result, sc.walls, sc.points, sc.clipped_reference(), sc.loop, sc.task_axes
    )


# ---------------------------------------------------------------------------------- the table
def _row(kind: str, name: str, runs: list[dict], simulated: dict) -> str:
    calls = np.concatenate([r["calls"] for r in runs]) * 1e6
    ticks = sum(r["ticks"] for r in runs)
    misses = sum(r["misses"] for r in runs)
    own = sum(1 for r in runs for _k, _late, call in r["missed"] if call > 1e-3)
    dev = max(r["figures"]["max_deviation"] for r in runs) * 1e3
    pen = max(r["figures"]["max_penetration"] for r in runs) * 1e3
    if kind == "local":
        ages = np.concatenate([r["ages"] for r in runs])
        fin = ages[np.isfinite(ages)] * 1e3
        delays = np.concatenate([r["delays"][r["delays"] > 0] for r in runs]) * 1e3
        seconds = sum(r["ticks"] for r in runs) * 1e-3
        rate = sum(r["plans"] for r in runs) / seconds
        plan = (
            f"{rate:.0f} | {median(list(delays)):.1f} / {percentile(delays, 99):.1f} | "
            f"{median(list(fin)):.1f} / {fin.max():.1f} | {int(np.sum(~np.isfinite(ages)))}"
        )
    else:
        plan = "- | - | - | -"
    each = " / ".join(f"{np.median(r['calls']) * 1e6:.0f}" for r in runs)
    return (
        f"| {name} | {kind} | {len(runs)} x {runs[0]['ticks']} | {np.median(calls):.0f} ({each}) | "
        f"{percentile(calls, 99):.0f} | {percentile(calls, 99.9):.0f} | {calls.max():.0f} | "
        f"{misses / ticks * 1e4:.1f} ({misses}; {own}) | {plan} | "
        f"{dev:.3f} ({simulated['max_deviation'] * 1e3:.3f}) "
        f"| {pen:.3f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=4, help="runs per scenario (default 4)")
    parser.add_argument("--quick", action="store_true", help="one run each, no horizon form")
    parser.add_argument("--no-pin", action="store_true", help="leave the processes unpinned")
    args = parser.parse_args()
    runs = 1 if args.quick else args.runs
    global PIN
    PIN = not args.no_pin and len(os.sched_getaffinity(0)) >= 2
    if PIN:
        os.sched_setaffinity(0, {1})
    load_before = os.getloadavg()
    stops, longest = stalls(12.0)
    busy_stops, busy_longest = stalls_beside_a_busy_core(12.0) if PIN else (0, 0.0)
    cases = [("panda_wall", "local"), ("panda_wall", "single-step"), ("fig4_7", "local")]
    cases += [("fig4_7", "single-step"), ("panda_wall", "gravity")]
    if not args.quick:
        cases += [("panda_wall", "horizon")]
    rows, medians, fifo = [], {}, False
    for name, kind in cases:
        n = 1 if kind == "horizon" else runs
        results = []
        for i in range(n):
            results.append(loop(kind, name))
            r = results[-1]
            print(
                f"{name} {kind} run {i + 1}: median {np.median(r['calls']) * 1e6:.0f} us, "
                f"max {r['calls'].max() * 1e6:.0f} us, misses {r['misses']}",
                flush=True,
            )
        simulated = run(name, kind).metrics if kind != "gravity" else results[0]["figures"]
        rows.append(_row(kind, name, results, simulated))
        fifo = results[0]["fifo"]
        medians[(name, kind)] = np.median(np.concatenate([r["calls"] for r in results]))
    ratios = [
        f"- {name}: the look-ahead loop's median call is "
        f"{medians[(name, 'local')] / medians[(name, 'single-step')]:.2f}x the single-step "
        "form's, measured in the same run."
        for name in ("panda_wall", "fig4_7")
    ]
    body = "\n".join(
        [
            f"Load average before the run: {load_before[0]:.2f} {load_before[1]:.2f} "
            f"{load_before[2]:.2f}. Processes: the control loop (core 1), the plant (core 1, "
            f"{'FIFO' if fifo else 'not FIFO: the system refused'}) and, for `local`, its "
            "planner worker (core 0, niceness +10); nothing else started."
            + ("" if PIN else " Not pinned (--no-pin).")
            + f" The machine's own stops, before the runs: a bare loop reading the clock on the "
            f"loop's core for 12 s saw {stops} gaps over 0.5 ms, the longest "
            f"{longest * 1e3:.1f} ms; the same while another process computes on core 0 (as "
            f"the planner does): {busy_stops} gaps, the longest {busy_longest * 1e3:.1f} ms. A "
            "tick caught in one misses its deadline, whatever the controller.",
            "",
            "| scenario | controller | ticks | call median (us) (each run's) | p99 | p99.9 | max | "
            "missed deadlines per 10,000 (count; calls over 1 ms) | plans per second | "
            "plan delay median / p99 (ms) "
            "| plan age median / max (ms) | ticks without a plan | max deviation, wall clock "
            "(simulated) (mm) | max penetration (mm) |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
            *rows,
            "",
            *ratios,
            "",
            "A process on these machines now and then runs two times slower throughout (the "
            "medians of the runs show it): the table pools the runs as they came.",
            "",
            "Missed deadlines: a command sent after the next deadline. Those whose call itself "
            "took over 1 ms are the controller's; the others started late because the machine "
            "stalled the loop or the plant: `gravity` (one RNEA, a controller that costs 5 us) "
            "in the same loop shows that floor.",
            "",
            '`local`: LocalAvoidance with `planner="realtime"` (the defaults: a plan asked for '
            "every 10 ticks when the worker is free, to start 10 ticks on). `horizon`: "
            "HorizonAvoidance, the look-ahead QP solved in the loop's call (0.1's local form): "
            "one run, to show what the loop does with a call longer than its period. A call "
            "is timed from the state's arrival to the command's; the deviation is against the "
            "wall-clipped reference over the path, from the plant's own states. Ticks without "
            "a plan: the first ones (the planner's first plan is due 10 ticks in) and any "
            "where the plan in use was older than `max_plan_age`. The plant waits for each "
            "command, so a late one changes when it steps, not how: for the single-step form "
            "and the gravity floor the wall-clock deviation equals the simulated one; `local`'s "
            "differs, its plans arriving at other ticks than the simulation's modelled latency "
            "puts them.",
        ]
    )
    write("realtime", "A wall-clock 1 kHz loop", body)


if __name__ == "__main__":
    main()
