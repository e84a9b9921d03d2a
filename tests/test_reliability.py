"""Reliability: hard cases in closed loop, Ctrl-C, determinism, memory over long runs, security.

Both on-line forms (the look-ahead ``LocalAvoidance`` and the single-step ``SingleStepAvoidance``)
go through the same hard cases: a start inside the wall, a wall that moves faster than the arm
can brake, torque limits too low to hold the arm against gravity, a reference that jumps far
through the wall in one tick. Every tick must give finite torques within the limits and report
its status; penetration must be bounded and must go away once the problem is feasible again.
"""

from __future__ import annotations

import ast
import fcntl
import http.server
import json
import os
import pty
import re
import signal
import struct
import subprocess
import sys
import termios
import threading
import time
import tracemalloc
from dataclasses import replace
from pathlib import Path

import fakes
import numpy as np
import pinocchio as pin
import pytest
from conftest import JumpReference, interruptible

import robots
from avoidance import Wall
from avoidance.paths import Hold
from controllers import (
    LocalAvoidance,
    LocalSettings,
    SimulationResult,
    SingleStepAvoidance,
    run,
    scenarios,
)
from controllers.experiments.metrics import point_clearances
from controllers.simulation import simulate
from robots.errors import ModelError

ROOT = Path(__file__).resolve().parent.parent
FORMS = [LocalAvoidance, SingleStepAvoidance]


def _loop(robot, ctl, q0, duration, v0=None):
    """Closed loop recording every tick's status; asserts finite torques within limits."""
    statuses, conflicts = [], []
    limit = getattr(ctl, "torque_limit", robot.effort_limit)

    def policy(t, q, v):
        tau = ctl(t, q, v)
        assert np.all(np.isfinite(tau)), t
        assert np.all(np.abs(tau) <= limit + 1e-9), (t, tau)
        statuses.append(ctl.diagnostics["fallback"])
        conflicts.append(list(ctl.diagnostics.get("conflicts", [])))
        return tau

    res = simulate(robot, policy, duration=duration, q0=q0, v0=v0)
    return res, statuses, conflicts


@pytest.mark.parametrize("form", FORMS)
def test_a_start_inside_the_wall_is_pushed_out_and_recovers(planar, form):
    q0 = np.array([-0.4, 1.4])
    tool = planar.ee_position(q0)
    wall = Wall((1, 0, 0), tool[0] + 0.02, name="wall")  # the tool 2 cm inside
    target = tool + np.array([0.05, 0.0, 0.0])  # on the free side
    ctl = form(planar, obstacles=[wall], kp=50.0, reference=Hold(target, 1.0))
    res, statuses, conflicts = _loop(planar, ctl, q0, 1.0)
    d = np.array([wall.distance(p) for p in res.ee])
    assert d[0] == pytest.approx(-0.02, abs=1e-9)
    # the first tick falls back, and names the tool's wall row among the rows that gave way
    assert statuses[0] == "relaxed"
    assert any("tool" in c and "wall" in c for c in conflicts[0]), conflicts[0]
    assert d.min() >= -0.02 - 1e-3  # at rest under gravity: at most 1 mm deeper on the way
    out = np.flatnonzero(d >= 0.0)
    assert out.size and out[0] < 300  # out within 0.3 s ...
    assert np.all(d[out[0] :] >= -0.05e-3)  # ... and stays out
    assert statuses[-1] == "qp"  # back to the regular QP


@pytest.mark.parametrize("form", FORMS)
def test_a_wall_faster_than_the_arm_can_brake(planar, form):
    """The wall sweeps into the tool at 3 m/s for 80 ms, then stops 21 cm past its start."""
    q0 = np.array([-0.4, 1.4])
    x0 = planar.ee_position(q0)[0]

    def face(t):  # free: x <= face(t); 3 cm in front of the tool, then sweeping in
        return x0 + 0.03 - 3.0 * min(max(t - 0.05, 0.0), 0.08)

    wall = Wall((-1, 0, 0), lambda t: -face(t), name="sweeping wall")
    ctl = form(planar, obstacles=[wall], kp=50.0, reference=Hold(planar.ee_position(q0), 1.5))
    res, statuses, _ = _loop(planar, ctl, q0, 1.5)
    d = np.array([wall.distance(p, t=t) for p, t in zip(res.ee, res.t, strict=True)])
    depth = -d.min()
    # bounded, per form (the wall itself travels 0.27 m): the look-ahead form never lets it in
    # (measured 0), the single-step form 0.63 mm
    assert depth <= {LocalAvoidance: 0.05e-3, SingleStepAvoidance: 2e-3}[form], depth
    settled = res.t > 1.0  # the wall has stopped at 0.14 s: the arm must be out by then
    assert np.all(d[settled] >= -0.05e-3), (form.__name__, d[settled].min())
    assert statuses[-1] == "qp"


@pytest.mark.parametrize("form", FORMS)
def test_torque_limits_too_low_for_gravity(planar, form):
    """2 N m cannot hold 1 kg links out straight: the torques sit at the limit, the arm sags,
    and the controller reports the sag it could not prevent as its task error."""
    q0 = np.array([0.0, 0.3])
    target = planar.ee_position(q0)
    ctl = form(
        planar,
        obstacles=[Wall((1, 0, 0), -5.0)],
        kp=50.0,
        torque_limit=2.0,
        reference=Hold(target, 0.6),
    )
    res, statuses, _ = _loop(planar, ctl, q0, 0.6)
    assert np.all(np.abs(res.tau) <= 2.0 + 1e-9)
    assert np.all(np.isfinite(res.q))
    assert res.ee[-1][1] < target[1] - 0.05  # it sagged: the limits, not a silent lie
    assert set(statuses) == {"qp"}  # a feasible QP every tick: too weak is not a failure
    at_limit = np.any(np.abs(res.tau) >= 2.0 - 1e-9, axis=1)
    assert at_limit.mean() > 0.15, at_limit.mean()  # it pushed as hard as it was allowed to
    # the last tick's report is the sag, measured at the state it was given (the tool there)
    assert ctl.diagnostics["task_error"] == pytest.approx(
        np.linalg.norm(res.ee[-1] - target), abs=1e-9
    )


@pytest.mark.parametrize("form", FORMS)
def test_a_reference_jumping_through_the_wall_in_one_tick(planar, form):
    q0 = np.array([-0.9, 2.0])
    tool = planar.ee_position(q0)
    wall = Wall((1, 0, 0), tool[0] - 0.05, name="wall")
    behind = tool - np.array([0.5, 0.0, 0.0])  # 45 cm behind the wall
    ctl = form(planar, obstacles=[wall], kp=100.0, reference=JumpReference(tool, behind, 0.05, 0.5))
    res, statuses, _ = _loop(planar, ctl, q0, 0.5)
    clear = point_clearances(planar, res.q, [wall], None)
    assert clear.min() >= -0.05e-3, clear.min()
    assert statuses.count("brake") == 0


# ---------------------------------------------------------------------------------- Ctrl-C
def test_simulate_returns_the_ticks_before_an_interrupt(planar):
    def make():
        return SingleStepAvoidance(
            planar, obstacles=[Wall((1, 0, 0), 0.3)], kp=95.0, reference=Hold([1.0, 0.5, 0.0], 1.0)
        )

    full = simulate(planar, make(), duration=0.2, q0=[-0.5, 1.5])
    ctl = make()
    calls = []

    def interrupted(t, q, v):
        calls.append(t)
        if len(calls) > 50:
            raise KeyboardInterrupt
        return ctl(t, q, v)

    part = simulate(planar, interrupted, duration=0.2, q0=[-0.5, 1.5], on_interrupt="return")
    assert len(part.t) == 50 and part.metadata["interrupted"] is True
    assert part.metadata["interrupted_at"] == pytest.approx(0.049)
    np.testing.assert_array_equal(part.q, full.q[:50])  # the same ticks, bit for bit
    assert all(len(v) == 50 for v in part.diagnostics.values())
    with pytest.raises(KeyboardInterrupt):
        simulate(planar, interrupted, duration=0.2, q0=[-0.5, 1.5])


# the look-ahead QP solved every tick: about 25 s of work, long enough to be interrupted
_SLOW_RUN = ("--method", "horizon", "--no-plot")


class _Terminal:
    """A terminal for the run's stderr, read as it comes: :meth:`wait_for_ticks` waits on the
    progress bar the command draws there (on a terminal only).

    The event waited on is the simulation's own progress, not a time: the run is interrupted
    once it is well into its ticks, however slow the machine.
    """

    def __init__(self) -> None:
        self.master, self.slave = pty.openpty()
        size = struct.pack("HHHH", 24, 120, 0, 0)  # a new terminal is 0 wide: tqdm draws nothing
        fcntl.ioctl(self.slave, termios.TIOCSWINSZ, size)
        self.text, self._ticks, self._reached = "", 0, threading.Event()
        self._thread = threading.Thread(target=self._read, daemon=True)

    def start(self) -> None:
        """After the process has the terminal: read it until the process closes it."""
        os.close(self.slave)
        self._thread.start()

    def _read(self) -> None:
        while True:
            try:
                chunk = os.read(self.master, 1024)
            except OSError:  # the process closed its end
                break
            if not chunk:
                break
            self.text += chunk.decode(errors="replace")
            counts = re.findall(r"(\d+)/(\d+) \[", self.text[-400:])
            if self._ticks and counts and int(counts[-1][0]) >= self._ticks:
                self._reached.set()
        self._reached.set()  # nothing more will come

    def wait_for_ticks(self, ticks: int, timeout: float = 120.0) -> None:
        self._ticks = ticks
        assert self._reached.wait(timeout), "the run showed no progress"

    def all(self, timeout: float = 60.0) -> str:
        self._thread.join(timeout)
        os.close(self.master)
        return self.text


def test_ctrl_c_in_the_command_leaves_a_loadable_partial_result(tmp_path):
    exe = Path(sys.executable).with_name("armguard")
    err = _Terminal()
    proc = subprocess.Popen(
        [str(exe), "run", "fig4_8", *_SLOW_RUN, "--out", str(tmp_path)],
        stdout=subprocess.PIPE,
        stderr=err.slave,
        text=True,
        preexec_fn=interruptible,
    )
    err.start()
    err.wait_for_ticks(200)  # well into the 12 s simulation (the bar shows after 1 s)
    assert proc.poll() is None, "the run ended before the interrupt"
    proc.send_signal(signal.SIGINT)
    out = proc.stdout.read()
    proc.wait(timeout=60)
    assert proc.returncode == 130, err.all()
    assert "Traceback" not in err.all()
    assert "interrupted at t = " in out
    result = SimulationResult.load(tmp_path / "fig4_8" / "trajectory.npz")
    assert result.metadata["interrupted"] is True
    assert 0 < len(result.t) < 12001
    assert np.all(np.isfinite(result.q))
    metrics = json.loads((tmp_path / "fig4_8" / "metrics.json").read_text())
    assert metrics["metadata"]["interrupted"] is True
    assert metrics["metrics"]["max_penetration"] == pytest.approx(result.metrics["max_penetration"])


# ---------------------------------------------------------------------------------- determinism
@pytest.mark.parametrize("method", ["local", "single-step"])
def test_two_runs_are_bit_identical(method):
    sc = replace(scenarios.get("fig4_7"), hold=0.5)
    a, b = run(sc, method), run(sc, method)
    for key in ("q", "v", "tau", "ee"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
    np.testing.assert_array_equal(a.diagnostics["status"], b.diagnostics["status"])


# ---------------------------------------------------------------------------------- memory
def _ticks(ctl, robot, q, v, n, dt=1e-3):
    data = robot.model.createData()
    for k in range(n):
        tau = ctl(k * dt, q, v)
        a = pin.aba(robot.model, data, q, v, tau)
        v = v + dt * a
        q = pin.integrate(robot.model, q, dt * v)
    return q, v


def _rss() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


@pytest.mark.parametrize(
    ("form", "measure"), [(SingleStepAvoidance, "tracemalloc"), (LocalAvoidance, "rss")]
)
def test_memory_stays_flat_over_10000_ticks(form, measure):
    """After a warm-up, 10,000 more ticks (the reference circling past a wall) leave less than
    1 MB more memory: tracemalloc's count for the single-step form; the resident set size for the
    look-ahead form (tracemalloc makes its many small numpy temporaries 15x slower).
    benchmarks/long_run.py runs 100,000 ticks of each."""
    robot = robots.load("planar_2link")
    sc = scenarios.get("fig4_7")
    from avoidance.paths import Sequence as Seq

    loops = Seq([sc.path] * 40)
    # the look-ahead form with 4 knots instead of 16: the same code paths, 4x fewer numbers
    extra = {"settings": LocalSettings(horizon=4)} if form is LocalAvoidance else {}
    ctl = form(robot, obstacles=sc.walls, kp=95.0, reference=loops, **extra)
    q, v = ctl.robot.q0 + np.array([-1.19, 2.37]), np.zeros(2)
    q, v = _ticks(ctl, robot, q, v, 1000)
    if measure == "tracemalloc":
        tracemalloc.start()
        try:
            before = tracemalloc.take_snapshot()
            _ticks(ctl, robot, q, v, 10_000)
            after = tracemalloc.take_snapshot()
        finally:
            tracemalloc.stop()
        growth = sum(s.size_diff for s in after.compare_to(before, "filename"))
    else:
        before = _rss()
        _ticks(ctl, robot, q, v, 10_000)
        growth = _rss() - before
    assert growth < 1_000_000, growth


# ---------------------------------------------------------------------------------- security
def test_no_user_string_is_ever_evaluated_as_code():
    """No eval, exec, compile or pickle loading anywhere in the package's source."""
    banned = {"eval", "exec", "compile", "__import__"}
    for folder in ("robots", "avoidance", "controllers"):
        for path in (ROOT / folder).rglob("*.py"):
            tree = ast.parse(path.read_text(), filename=str(path))
            for node in ast.walk(tree):
                if isinstance(node, ast.Call):
                    name = getattr(node.func, "id", getattr(node.func, "attr", ""))
                    assert name not in banned, f"{path}:{node.lineno}: {name}"
                    func = node.func
                    owner = getattr(getattr(func, "value", None), "id", "")
                    loads = isinstance(func, ast.Attribute) and func.attr in ("load", "loads")
                    assert not (loads and owner in ("pickle", "marshal")), f"{path}: pickle"
    # results are read with allow_pickle=False
    assert "allow_pickle=False" in (ROOT / "controllers" / "simulation.py").read_text()


def test_loading_a_urdf_never_fetches_from_the_network(tmp_path):
    """A URDF whose mesh is an http URL: armguard loads no byte from it (a local server
    counts the requests) and says what is wrong."""
    hits = []

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            hits.append(self.path)
            self.send_response(404)
            self.end_headers()

        def log_message(self, *args):
            pass

    server = http.server.HTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        url = f"http://127.0.0.1:{server.server_port}/arm.stl"
        urdf = tmp_path / "remote_mesh.urdf"
        urdf.write_text(f"""<robot name="remote">
  <link name="base"/>
  <link name="arm"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1"
    iyz="0" izz="0.1"/></inertial>
    <visual><geometry><mesh filename="{url}"/></geometry></visual></link>
  <joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
</robot>""")
        # a guard on Pinocchio's own behaviour, which armguard relies on: it refuses the http
        # scheme, and armguard reports that as a ModelError naming the file
        with pytest.raises(ModelError, match=r"remote_mesh\.urdf"):
            robots.load(urdf)
        time.sleep(0.2)
    finally:
        server.shutdown()
    assert hits == []


# ---------------------------------------------------------------------------------- solver faults
@pytest.mark.parametrize("form", FORMS)
def test_a_forced_non_solved_status_falls_back_in_the_same_tick(planar, form):
    """Both forms: the solver 'solves', but reports an infeasible status: never trusted."""
    q, v, x = np.array([-1.1, 2.3]), np.zeros(2), [0.2, 0.0, 0.0]
    make = fakes.factory(main=fakes.status(3))  # primal infeasible, whatever was solved
    every = fakes.osqp_every_tick(form)
    ctl = form(planar, obstacles=[Wall((1, 0, 0), 0.3)], kp=95.0, workspace=make, **every)
    assert np.all(np.isfinite(ctl.torque(q, v, x)))
    assert ctl.diagnostics["fallback"] != "qp"
    assert "infeasible" in ctl.diagnostics["primary_status"]
    make.made["main"].fault = None
    ctl.torque(q, v, x)
    assert ctl.diagnostics["fallback"] == "qp"  # it continues


@pytest.mark.parametrize("form", FORMS)
def test_ctrl_c_during_an_osqp_solve_stops_the_controller(planar, form):
    """OSQP catches SIGINT while it solves and returns 'interrupted'; that must come back as
    a KeyboardInterrupt, not be taken for a failed QP (a fallback tick and a lost Ctrl-C).
    The solve is made to run for seconds (no termination check, 10^8 iterations), so the
    signal sent 0.3 s in lands inside it."""
    wall = Wall((1.0, 0.0, 0.0), 0.3)
    ctl = form(planar, obstacles=[wall], kp=95.0, kv=19.5, **fakes.osqp_every_tick(form))
    q = np.array([-1.186399552299, 2.372799104599])
    ctl.torque(q, np.zeros(2), [0.75, 0.0, 0.0])  # set up and warm
    ctl.workspace.update_settings(max_iter=10**8, check_termination=0)
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    started = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            ctl.torque(q, np.zeros(2), [0.74, 0.01, 0.0])
    finally:
        timer.cancel()
    assert time.perf_counter() - started < 5.0


def test_a_ctrl_c_osqp_swallowed_after_its_last_check_is_still_seen():
    """A SIGINT that reaches OSQP's handler after its last look at its flag leaves the status
    'solved': OSQP's own flag must still turn it into a KeyboardInterrupt. The race is made
    deterministic with OSQP's exported listener: its handler installed, SIGINT sent (and
    caught by it, not by Python), Python's handler restored, as at the end of such a solve."""
    import ctypes

    import scipy.sparse as sp
    from osqp import ext_builtin

    from avoidance.interrupts import raise_if_interrupted
    from avoidance.qp import OsqpWorkspace
    from avoidance.qp.workspace import SOLVED

    lib = ctypes.CDLL(ext_builtin.__file__)
    ws = OsqpWorkspace(sp.csc_matrix(np.eye(2)), sp.csc_matrix(np.eye(2)))
    assert ws.solve().solved  # a solve clears OSQP's flag (an earlier test may have set it)
    raise_if_interrupted(SOLVED)  # no interrupt yet: nothing raised
    lib.osqp_start_interrupt_listener()
    try:
        os.kill(os.getpid(), signal.SIGINT)  # delivered to OSQP's handler: swallowed
    finally:
        lib.osqp_end_interrupt_listener()
    assert lib.osqp_is_interrupted() != 0  # the status alone says nothing
    with pytest.raises(KeyboardInterrupt):
        raise_if_interrupted(SOLVED)


@pytest.mark.parametrize("form", FORMS)
def test_a_ctrl_c_from_the_workspace_reaches_the_caller(planar, form):
    """A KeyboardInterrupt out of a solve (what the workspace raises on an OSQP interrupt)
    goes through the controller: no fallback tick, nothing half-done."""

    def interrupted(real):
        raise KeyboardInterrupt

    make = fakes.factory(main=interrupted)
    every = fakes.osqp_every_tick(form)
    ctl = form(planar, obstacles=[Wall((1.0, 0.0, 0.0), 0.3)], kp=95.0, workspace=make, **every)
    q = np.array([-1.186399552299, 2.372799104599])
    with pytest.raises(KeyboardInterrupt):
        ctl.torque(q, np.zeros(2), [0.75, 0.0, 0.0])
    assert ctl.ticks == 0


def test_an_update_osqp_refuses_is_a_failed_solve_not_the_last_answer():
    """OSQP validates an update and, on a lower bound above an upper one, keeps its last data:
    its next solve would be 'solved' with the last problem's answer. The workspace reports a
    solver error instead, naming the rows, and the solve after a valid update is the new one's."""
    import scipy.sparse as sp

    from avoidance.qp import OsqpWorkspace
    from avoidance.qp.workspace import SOLVER_ERROR

    ws = OsqpWorkspace(sp.csc_matrix(np.eye(2)), sp.csc_matrix(np.eye(2)))
    ws.update(l=np.array([1.0, -1.0]), u=np.array([2.0, 1.0]))
    np.testing.assert_allclose(ws.solve().x, [1.0, 0.0], atol=1e-3)
    ws.update(l=np.array([3.0, -1.0]), u=np.array([2.0, 1.0]))  # row 0 crossed
    refused = ws.solve()
    assert refused.status == SOLVER_ERROR and refused.x is None
    assert "rows [0]" in refused.name
    ws.update(l=np.array([-2.0, 0.5]), u=np.array([-1.0, 1.0]))
    np.testing.assert_allclose(ws.solve().x, [-1.0, 0.5], atol=1e-3)


@pytest.mark.parametrize("form", FORMS)
def test_a_joint_far_past_its_limit_gets_a_joint_row_osqp_takes(form):
    """The Panda measured with joint 1 1.5 rad past its lower limit: its position barrier asks
    more (2,400 rad/s^2) than the velocity row lets it gain in one tick (1,875): the bounds
    would cross, and OSQP refused such an update and answered the last problem. The velocity
    row caps the barrier: the bounds meet, the QP is the tick's own (infeasible here, so the
    relaxed fallback), and the status says so."""
    panda = robots.load("panda")
    q = np.array(panda.q0, dtype=float)
    q[0] = panda.model.lowerPositionLimit[0] - 1.5
    v = np.zeros(7)
    v[0] = 0.3
    ctl = form(panda, obstacles=[Wall((1.0, 0.0, 0.0), 0.6)], kp=95.0)
    tau = ctl.torque(q, v, np.array([0.4, 0.1, 0.4]), check=False)
    assert np.all(np.isfinite(tau))
    tick = ctl if form is SingleStepAvoidance else ctl.tick
    assert np.all(tick.assembly.lower <= tick.assembly.upper)
    assert ctl.diagnostics["fallback"] == "relaxed"
    assert "infeasible" in ctl.diagnostics["primary_status"]
