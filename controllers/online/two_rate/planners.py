"""Where the look-ahead plans are made: in the loop's own call, or in a worker process.

:class:`~controllers.LocalAvoidance` asks for a plan every ``replan_ticks`` ticks and takes it
``plan_latency`` ticks later. Three ways to run the planner, one interface
(``submit``/``take``/``reset``/``close``):

- :class:`InlinePlanner` (``planner="inline"``): the plan is made inside the call that asks for
  it and handed over ``plan_latency`` ticks later. Deterministic; the asking call is slow.
- :class:`WorkerPlanner` with ``realtime=False`` (``planner="worker"``): a forked worker process
  makes the plan while the loop goes on; the tick it is due at waits for it if it is not in yet
  (a simulation's time stands still while the planner works). The same plans as inline, bit for
  bit; the loop's own calls stay short; the wait is reported apart (``plan_wait``).
- :class:`WorkerPlanner` with ``realtime=True`` (``planner="realtime"``): the same worker, and
  the loop never waits: a plan is taken when it has arrived, and a plan is asked for when the
  worker is free. What a wall-clock 1 kHz loop runs.

The worker and the loop exchange flat float arrays (:class:`Codec`), not pickled objects: a
request or a plan crosses the pipe in some ten microseconds. The prediction of the start state
(:func:`~controllers.online.horizon.plan.predicted`) is the planner's work, not the loop's.

A worker that dies is noticed (its pipe closes) at the next call that sends or waits, and in
the real-time mode within :data:`LIVENESS_CALLS` calls (the loop looks at the pipe only when the
worker's count of answers sent has moved, and every that many calls: no system call a tick);
it is reported (``diagnostics["planner_status"]``) and started again; the loop goes on
meanwhile with the plan it has, or, once that is too old, with the reference itself.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import select
import signal
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from controllers.online.horizon.plan import JointPlan, PlanRequest, answer
from controllers.online.single_step.tracked_plan import PlanStops
from controllers.online.tick_tasks import JointTask, PathTask, ReferenceTask, ToolTask

__all__ = ["MODES", "Codec", "InlinePlanner", "WorkerPlanner", "make_planner"]

#: The planner modes :class:`~controllers.LocalAvoidance` takes.
MODES = ("inline", "worker", "realtime")
_NONE: tuple = ()  # no plan came in (the common tick: nothing allocated)
#: A real-time loop's calls that find no answer look at the worker's pipe every this many.
LIVENESS_CALLS = 16


class InlinePlanner:
    """Plans in the caller's thread (see the module docstring).

    Args:
        planner: A :class:`~controllers.online.horizon.qp.HorizonAvoidance`.
    """

    realtime = False

    def __init__(self, planner: Any) -> None:
        self.planner = planner
        self.status = "idle"
        self.restarts = 0
        self._plans: dict[int, JointPlan] = {}
        self._pending: list[tuple[int, JointPlan | None]] = []

    @property
    def busy(self) -> bool:
        """Whether a plan is being made (never, once a call returns)."""
        return False

    def submit(self, due: int, request: PlanRequest) -> None:
        """Make the plan of ``request`` now; it is handed over at tick ``due``."""
        plan = answer(self.planner, request, self._plans)
        self.status = "planned" if plan is not None else _failed(self.planner)
        self._pending.append((due, plan))

    def take(self, tick: int) -> tuple[Sequence[JointPlan], float]:
        """The plans due by ``tick`` (oldest first) and the time waited for them (s)."""
        if not self._pending or self._pending[0][0] > tick:
            return _NONE, 0.0
        ready = [plan for due, plan in self._pending if due <= tick and plan is not None]
        self._pending = [(due, plan) for due, plan in self._pending if due > tick]
        return ready, 0.0

    def reset(self) -> None:
        """Forget the plans."""
        self.planner.reset()
        self._plans.clear()
        self._pending.clear()
        self.status = "idle"

    def close(self) -> None:
        """Nothing to stop."""


class Codec:
    """Requests and plans as flat float64 buffers (both sides know the model and the knots).

    Args:
        planner: The :class:`~controllers.online.horizon.qp.HorizonAvoidance` both sides have.
    """

    KINDS = (PathTask, ToolTask, JointTask)  # a request's task, by its index

    def __init__(self, planner: Any) -> None:
        model, hz = planner.model, planner.horizon
        self.nq, self.nv, self.N = model.nq, model.nv, hz.N
        verifier = getattr(planner, "stop_verifier", None)
        self.stops = 0 if verifier is None else planner.stop_count  # a plan's stops carried
        self.dt = planner.dt
        self.template = JointPlan.from_stages(
            0.0, np.zeros(self.nq), np.zeros(self.nv), hz.h, np.zeros((hz.N, self.nv)), 0.0
        )

    def request(self, r: PlanRequest) -> bytes:
        """``r`` as bytes."""
        kind = self.KINDS.index(type(r.task))
        head = np.array([r.seq, r.t, r.ahead, kind, r.base], dtype=float)
        return np.concatenate([head, r.q, r.v, *r.task]).tobytes()

    def read_request(self, data: bytes) -> PlanRequest:
        """The :class:`~controllers.online.horizon.plan.PlanRequest` of ``data``."""
        x = np.frombuffer(data, dtype=float)
        nq, nv = self.nq, self.nv
        kind = self.KINDS[int(x[3])]
        q, v, rest = x[5 : 5 + nq], x[5 + nq : 5 + nq + nv], x[5 + nq + nv :]
        task: ReferenceTask = PathTask()
        if kind is ToolTask:
            task = ToolTask(rest[:3], rest[3:6], rest[6:9])
        elif kind is JointTask:
            task = JointTask(rest[:nq], rest[nq : nq + nv], rest[nq + nv :])
        return PlanRequest(int(x[0]), float(x[1]), float(x[2]), q, v, task, int(x[4]))

    def plan(self, p: JointPlan) -> bytes:
        """``p`` as bytes."""
        head = np.array([p.seq, p.t0, p.requested, p.plan_time])
        stops = () if not self.stops else (p.stops.beta, p.stops.clearance)
        parts = [head, p.q0, p.v0, p.a.ravel(), p.dq.ravel(), p.vel.ravel(), *stops]
        return b"P" + np.concatenate(parts).tobytes()

    def read_plan(self, data: bytes) -> JointPlan:
        """The plan of ``data`` (the knot times are the template's)."""
        # a copy: aligned and writable, as an inline plan's arrays (numba compiles the
        # tracking kernel for one kind of array: read-only ones from the pipe were a second)
        x = np.frombuffer(data, dtype=float, offset=1).copy()
        nq, nv, N, J = self.nq, self.nv, self.N, self.stops
        i = 4 + nq + nv
        stages = x[i : i + 3 * N * nv].reshape(3, N, nv)
        stops = None
        if J:
            beta, clear = x[i + 3 * N * nv :].reshape(2, J)
            stops = PlanStops(float(x[1]) + self.dt, self.dt, beta, clear)
        t = self.template
        return JointPlan(
            float(x[1]),
            x[4 : 4 + nq],
            x[4 + nq : i],
            t.starts,
            stages[0],
            stages[1],
            stages[2],
            t.duration,
            float(x[2]),
            float(x[3]),
            seq=int(x[0]),
            stops=stops,
        )


class WorkerPlanner:
    """Plans in a forked worker process (see the module docstring).

    Args:
        planner: A :class:`~controllers.online.horizon.qp.HorizonAvoidance`; the worker gets a
            copy of it as it is at the fork (the parent's is never used to plan).
        realtime: Never wait for a plan (the wall-clock loop); else wait at its due tick.
        timeout: The longest wait for a due plan (s) before the worker counts as hung (it is
            then stopped, reported and started again).
    """

    def __init__(self, planner: Any, *, realtime: bool = False, timeout: float = 30.0) -> None:
        self.planner, self.realtime, self.timeout = planner, bool(realtime), float(timeout)
        self.codec = Codec(planner)
        self.status = "starting"
        self.restarts = 0
        self._process: Any = None
        self._conn: Any = None
        self._due: list[int] = []
        self._start()

    # ------------------------------------------------------------------ the process
    def _start(self) -> None:
        context = mp.get_context("fork")  # the worker inherits the planner: nothing pickled
        parent, child = context.Pipe()
        self._sent = context.RawValue("q", 0)  # answers the worker has sent (it writes this)
        self._read, self._quiet = 0, 0  # answers read here; calls that found none since
        self._process = context.Process(
            target=_serve,
            args=(self.planner, self.codec, child, self._sent),
            daemon=True,
            name="armguard-planner",
        )
        self._process.start()
        child.close()
        self._conn, self._due = parent, []
        self._poller = select.poll()  # one poller for the pipe: Connection.poll makes one a call
        self._poller.register(parent.fileno(), select.POLLIN)
        self.status = "idle"

    def _restart(self, why: str) -> None:
        code = self._process.exitcode if self._process is not None else None
        self._stop()
        self.restarts += 1
        self._start()
        self.status = f"restarted: {why} (exit code {code})"

    def _stop(self) -> None:
        if self._process is not None and self._process.is_alive():
            self._process.kill()
        if self._process is not None:
            self._process.join(1.0)
        if self._conn is not None:
            self._conn.close()

    @property
    def pid(self) -> int | None:
        """The worker's process id."""
        return None if self._process is None else self._process.pid

    @property
    def busy(self) -> bool:
        """Whether a plan asked for has not come back."""
        return bool(self._due)

    # ------------------------------------------------------------------ the interface
    def submit(self, due: int, request: PlanRequest) -> None:
        """Send ``request`` to the worker; its plan is due at tick ``due``."""
        try:
            self._conn.send_bytes(self.codec.request(request))
        except (BrokenPipeError, EOFError, OSError):
            self._restart("the planner process died")
            return
        self._due.append(due)
        if not self.status.startswith("restarted"):  # a restart is reported until a plan comes
            self.status = "planning"

    def take(self, tick: int) -> tuple[Sequence[JointPlan], float]:
        """The plans in by now (oldest first), and the time waited for them (s).

        Not real-time: waits for every plan due by ``tick``. Real-time: takes what has arrived.
        """
        if not self._due or self._nothing_in():
            return _NONE, 0.0
        plans, waited = [], 0.0
        try:
            while self._due:
                if not self._poller.poll(0):
                    if self.realtime or self._due[0] > tick:
                        break
                    started = time.perf_counter()
                    if not self._conn.poll(self.timeout):
                        self._restart(f"no plan within {self.timeout:g} s")
                        break
                    waited += time.perf_counter() - started
                data = self._conn.recv_bytes()
                self._read += 1
                self._due.pop(0)
                if data[:1] == b"P":
                    plans.append(self.codec.read_plan(data))
                    self.status = "planned"
                else:
                    self.status = data[1:].decode()
        except (EOFError, OSError):
            self._restart("the planner process died")
        return plans, waited

    def _nothing_in(self) -> bool:
        """Real-time: no answer has been sent since the last read (no system call).

        The worker counts the answers it has sent in shared memory. The pipe itself is looked
        at on every :data:`LIVENESS_CALLS`-th call that finds none, so that a worker that died
        is still noticed (its pipe closes) within that many ticks.
        """
        if not self.realtime or self._sent.value != self._read:
            return False
        self._quiet += 1
        return bool(self._quiet % LIVENESS_CALLS)

    def reset(self) -> None:
        """Forget the plans: answers still in flight are dropped, the worker's planner reset.

        The worker is not started again (a new fork would make the loop's first ticks copy
        the pages it writes).
        """
        try:
            while self._due:
                if not self._conn.poll(self.timeout):
                    self._restart(f"no plan within {self.timeout:g} s")
                    return
                self._conn.recv_bytes()
                self._read += 1
                self._due.pop(0)
            self._conn.send_bytes(b"R")
        except (BrokenPipeError, EOFError, OSError):
            self._restart("the planner process died")
            return
        self.status = "idle"

    def close(self) -> None:
        """Stop the worker."""
        self._stop()
        self._process = None
        self.status = "closed"

    def __del__(self) -> None:
        try:
            self._stop()
        except Exception:  # interpreter shutdown: nothing left to report to
            pass


def _serve(planner: Any, codec: Codec, conn: Any, sent: Any) -> None:
    """The worker's loop: a request in, its plan (or why not) out, counted in ``sent``.

    Ctrl-C is the loop's to handle: the worker ignores it and ends when its pipe closes. It
    runs at a lower priority than the loop (niceness +10), so that on a busy machine the loop's
    ticks come first: a late plan is tolerated, a late tick is not.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.nice(10)
    plans: dict[int, JointPlan] = {}
    while True:
        try:
            data = conn.recv_bytes()
        except (EOFError, OSError):
            return
        if data == b"R":
            planner.reset()
            plans.clear()
            continue
        request = codec.read_request(data)
        plan = answer(planner, request, plans)
        conn.send_bytes(codec.plan(plan) if plan is not None else b"F" + _failed(planner).encode())
        sent.value += 1  # after the bytes are in the pipe: the loop reads them without waiting


def _failed(planner: Any) -> str:
    d = planner.diagnostics
    return f"no plan: {d['fallback']} ({d['primary_status']})"


def make_planner(mode: str, planner: Any) -> InlinePlanner | WorkerPlanner:
    """The planner runner of ``mode`` (one of :data:`MODES`)."""
    if mode == "inline":
        return InlinePlanner(planner)
    return WorkerPlanner(planner, realtime=mode == "realtime")
