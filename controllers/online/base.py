"""What both on-line controllers share: their setup, the inputs of a tick, its report.

:class:`OnlineController` is the base of :class:`~controllers.LocalAvoidance` and
:class:`~controllers.SingleStepAvoidance`: it keeps the checked :class:`~.setup.Setup` as
attributes (``robot``, ``obstacles``, ``points``, ``kp``, ``kv``, ``dt``, ``reference``,
``task_axes``, ``torque_limit``, ``q_min``, ``q_max``, ``v_max``, ``strict``...), checks a
tick's inputs (:meth:`OnlineController.inputs`), counts the levels of the fallback ladder
(``failures``, ``ticks``) and builds the tick's :class:`~.report.TickReport` when
``diagnostics`` is read (a tick stores its figures; the report is made on demand, so a loop that
never reads it never pays for it).
"""

from __future__ import annotations

from time import perf_counter
from typing import Any

import numpy as np

from avoidance.qp.assembly import Assembly
from controllers.online.report import FALLBACKS, LEVEL, TickFigures, TickReport
from controllers.online.setup import Setup
from controllers.online.tick_tasks import JointTask, PathTask, TickInputs, ToolTask
from robots.errors import InvalidParameter
from robots.validate import as_scalar, as_vector

__all__ = ["OnlineController"]


class OnlineController:
    """The base of the on-line forms (see the module docstring).

    Attributes:
        setup: The checked arguments.
        s: The settings.
        assembly: The QP (set by the form).
        failures: Ticks per fallback level.
        ticks: Ticks so far.
    """

    assembly: Assembly
    #: The report's planning fields after ``pair_state`` (see :class:`~.report.TickReport`).
    _report_extra: dict = {}  # noqa: RUF012 (read only)
    observer: Any = None  # a DisturbanceObserver, in the forms that have one
    gatekeeper: Any = None  # the safety gate, in the forms that have one
    predictor: Any = None  # a StatePredictor where the state is late (``state_delay``)
    predicts = True  # whether inputs() brings a late state forward (not a form's inner tick)
    #: Whether a tick samples the ``reference`` path at ``t`` (a :class:`ToolTask`), or hands
    #: the form a :class:`PathTask` (the look-ahead forms sample it along their horizon).
    samples_reference = True

    def __init__(self, setup: Setup, settings: Any, settings_type: type) -> None:
        if not isinstance(settings, settings_type):
            raise InvalidParameter("settings", settings, f"a controllers.{settings_type.__name__}")
        self.setup, self.s = setup, settings
        self.robot = setup.robot
        self.obstacles, self.points = list(setup.obstacles), list(setup.points)
        self.kp, self.kv, self.dt, self.reference = setup.kp, setup.kv, setup.dt, setup.reference
        self.task_axes, self._axis_w = setup.task_axes, setup.axis_weights
        self.joint_kp, self.joint_kv = setup.joint_kp, setup.joint_kv
        self.torque_limit, self.q_min, self.q_max = setup.torque_limit, setup.q_min, setup.q_max
        self.v_max, self.strict = setup.v_max, setup.strict
        self.n = setup.robot.nv
        self.collision = setup.collision  # the collision geometry's pairs, after the points'
        extra = 0 if self.collision is None else self.collision.count
        self.n_pairs = len(self.points) * len(self.obstacles) + extra
        self.failures = dict.fromkeys(FALLBACKS, 0)
        self.ticks = 0
        self._tick: TickFigures | None = None
        self._report: TickReport | None = None
        self._zero, self._zero3 = np.zeros(self.n), np.zeros(3)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The simulation policy form: ``torque(q, v, t=t)`` along the ``reference``."""
        return self.torque(q, v, t=t)

    def torque(
        self,
        q: Any,
        v: Any,
        x_ref: Any = None,
        xd_ref: Any = None,
        xdd_ref: Any = None,
        *,
        t: float = 0.0,
        q_ref: Any = None,
        v_ref: Any = None,
        a_ref: Any = None,
        check: bool = True,
    ) -> np.ndarray:
        """Joint torques (N m), shape (nv,), for the measured state ``(q, v)`` at time ``t`` (s).

        Args:
            q: Configuration (rad), (nq,).
            v: Joint velocity (rad/s), (nv,).
            x_ref: The tool position reference now (m), (3,); default the ``reference`` path
                (the look-ahead forms sample it along their horizon, and extrapolate a given
                ``x_ref`` with constant acceleration).
            xd_ref: Its velocity (m/s), (3,); default 0.
            xdd_ref: Its acceleration (m/s^2), (3,); default 0.
            t: Time (s): for the reference path, moving obstacles and the plans' stamps.
            q_ref: A joint-space reference (rad), (nq,), in place of the tool's on this tick
                (and in the plans asked for on it); the distance and limit rows still apply.
            v_ref: Its velocity (rad/s), (nv,); default 0.
            a_ref: Its acceleration (rad/s^2), (nv,); default 0.
            check: Validate the inputs (a loop with its own clean arrays may pass False).

        Raises:
            InvalidParameter: bad input (NaN, shape), or no reference at all.
            SolverFailure: in ``strict`` mode, when the QP fails.
        """
        started = perf_counter()
        references = (x_ref, xd_ref, xdd_ref, t, q_ref, v_ref, a_ref)
        inputs = self.inputs(q, v, *references, check=check, sample=self.samples_reference)
        return self._torque_for(inputs, started)

    def _torque_for(self, inputs: TickInputs, started: float) -> np.ndarray:
        """The form's tick on checked inputs; ``started``: the call's start (``perf_counter``)."""
        raise NotImplementedError

    @property
    def n_rows(self) -> int:
        """Rows of the QP."""
        return self.assembly.n_rows

    @property
    def nx(self) -> int:
        """Variables of the QP."""
        return self.assembly.nx

    @property
    def diagnostics(self) -> TickReport | dict:
        """The last tick's :class:`~.report.TickReport` (``{}`` before the first tick)."""
        if self._report is None:
            if self._tick is None:
                return {}
            seen = 0.0 if self.observer is None else float(np.abs(self.observer.estimate).max())
            gate = {} if self.gatekeeper is None else self.gatekeeper.figures._asdict()
            self._report = self._tick.report(**self._report_extra, disturbance=seen, **gate)
        return self._report

    def row_name(self, row: int) -> str:
        """A readable name of QP row ``row`` (e.g. ``"barrier[tool, wall x = 0.3 m]"``)."""
        return self.assembly.row_name(row)

    def _count(self, level: str) -> int:
        """Count a tick at ``level``; returns the level's number."""
        self.failures[level] += 1
        self.ticks += 1
        return LEVEL[level]

    def _store(self, figures: TickFigures) -> None:
        """Keep this tick's figures (its report is made when ``diagnostics`` is read)."""
        self._tick = figures
        self._report = None

    def inputs(
        self,
        q: Any,
        v: Any,
        x_ref: Any,
        xd_ref: Any,
        xdd_ref: Any,
        t: Any,
        q_ref: Any,
        v_ref: Any,
        a_ref: Any,
        *,
        check: bool,
        sample: bool,
    ) -> TickInputs:
        """A tick's inputs checked (``check``) and completed, as one :class:`TickInputs`.

        ``(q, v)`` is brought forward where the state is late (``predictor``). The task: a
        :class:`JointTask` with ``q_ref``, a :class:`ToolTask` with ``x_ref`` (missing rates of
        a reference are 0), else the reference path: sampled at ``t`` when ``sample``
        (a :class:`ToolTask`), else a :class:`PathTask` (the form samples it).

        Raises:
            InvalidParameter: a bad input, or no reference at all.
        """
        r = self.robot
        if check:
            q, v = r.check_configuration(q), r.check_velocity(v)
            t = as_scalar("t", t)
        if self.predictor is not None and self.predicts:  # a late state, brought to now
            q, v = self.predictor.predict(q, v, t)
        if q_ref is not None:
            if check:
                q_ref = r.check_configuration(q_ref, "q_ref")
                v_ref = None if v_ref is None else r.check_velocity(v_ref, "v_ref")
                a_ref = None if a_ref is None else r.check_velocity(a_ref, "a_ref")
            v_ref = self._zero if v_ref is None else v_ref
            a_ref = self._zero if a_ref is None else a_ref
            return TickInputs(q, v, t, JointTask(q_ref, v_ref, a_ref))
        if x_ref is None:
            if self.reference is None:
                raise InvalidParameter(
                    "x_ref", None, "a (3,) tool reference, or reference= at init"
                )
            task = ToolTask(*self.reference.sample(t)) if sample else PathTask()
            return TickInputs(q, v, t, task)
        if check:
            x_ref = as_vector("x_ref", x_ref, 3)
            xd_ref = None if xd_ref is None else as_vector("xd_ref", xd_ref, 3)
            xdd_ref = None if xdd_ref is None else as_vector("xdd_ref", xdd_ref, 3)
        xd_ref = self._zero3 if xd_ref is None else xd_ref
        xdd_ref = self._zero3 if xdd_ref is None else xdd_ref
        return TickInputs(q, v, t, ToolTask(x_ref, xd_ref, xdd_ref))
