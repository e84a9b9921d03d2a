"""The fallback ladder's levels and the typed report of one tick, for both on-line forms.

Both forms try, in the same tick and in this order, the levels of :data:`FALLBACKS`: the QP
(``"qp"``), the single-step QP on the measured state (``"single-step"``) and the previous tick's
plan shifted by one tick (``"previous"``; these two the look-ahead QP only: the single-step
form is the first, and has no plan), the relaxed QP (``"relaxed"``) and the brake
(``"brake"``). A level's number is its index in :data:`FALLBACKS`, the same in every form.

Every tick leaves a :class:`TickReport`: ``controller.diagnostics``. It is a frozen record and a
read-only mapping (``report["fallback"]``, ``report.get("conflicts")``); ``as_dict()`` gives a
plain dict for recording.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import MISSING, dataclass, fields, replace
from typing import Any, NamedTuple

import numpy as np

from robots.moved import renamed

__all__ = [
    "FALLBACKS",
    "LEVEL",
    "SINGLE_STEP_FALLBACKS",
    "PlanFigures",
    "TickFigures",
    "TickReport",
]

#: The fallback levels, in the order they are tried; ``diagnostics["status"]`` is the index.
FALLBACKS = ("qp", "single-step", "previous", "relaxed", "brake")
#: The number of each level.
LEVEL = {name: i for i, name in enumerate(FALLBACKS)}
#: The levels the single-step form uses (it has no plan to fall back on).
SINGLE_STEP_FALLBACKS = ("qp", "relaxed", "brake")


@dataclass(frozen=True, slots=True)
class TickReport(Mapping):
    """What one tick did.

    Attributes:
        status: The level used, an index into :data:`FALLBACKS`.
        fallback: Its name.
        osqp_status: The status of the last solve (OSQP's words, or the solver's error);
            ``"unconstrained optimum"`` on a single-step tick whose cost's own minimum held
            every row (its exact answer: OSQP was not called; :mod:`avoidance.qp.unconstrained`).
        primary_status: Why the QP itself was not used ("" on a ``"qp"`` tick).
        iterations: OSQP iterations of the tick's solves (0 when OSQP was not called).
        solve_time: OSQP's own solve time (and polish) of the tick's solves (s), without the
            update (in 0.1 the look-ahead form's included it).
        update_time: OSQP's own update time before the QP's solve (s): the KKT
            refactorisation when the matrices changed.
        tick_time: The whole call (s).
        violation: The worst miss of a checked row (those acting on the applied
            acceleration) by the answer applied, in units of each row's tolerance (accepted up
            to 1; inf on a brake tick). A *solved* single-step answer is not checked: its
            OSQP primal residual over the tolerance.
        inaccurate: 1 if the answer is not a fully solved QP.
        rows_on: Distance rows switched on.
        rows_binding: Those at their bound (a non-zero multiplier; 0 on a fallback tick).
        min_distance: The nearest pair now (m).
        task_error: The tool's distance to its reference now (m; rad for a joint task).
        conflicts: The rows the relaxed fallback softened, by name.
        pair_state: One int8 per (point, obstacle) pair, point-major: 0 free, 1 its rows are
            on, 2 one of them binding (what the playback colours the points by).
        plan_age: Age of the plan the tick tracked (s): now minus the time of the measured
            state it was planned from; ``inf`` when the tick tracked the reference itself (the
            single-step form always; :class:`~controllers.LocalAvoidance` without a young
            enough plan); 0 for :class:`~controllers.online.horizon.qp.HorizonAvoidance`, which
            plans in the tick.
        plan_time: Wall time the newest plan took to make (s).
        plan_wait: Wall time this tick waited for a due plan (s; the ``"worker"`` planner in a
            simulation), not counted in ``tick_time``.
        plan_delay: Time from the measured state the newest plan was asked from to its arrival
            in the loop (s, the loop's time; 0 before the first).
        plans: Plans received so far.
        planner_status: The planner's last status ("" for the forms without one).
        disturbance: The largest joint torque the disturbance observer estimates the model
            misses (N m, the max over the joints of its estimate's magnitude; 0 when off:
            :mod:`~controllers.online.observer`).
        command: What the safety gate sent (:mod:`~controllers.online.single_step.gate`): ``"qp"``,
            the tick's own torque (its stop verified), or ``"backup"``, the kept stop's; ``""``
            with the gate off.
        stop_clearance: The kept stop's verified clearance (m; inf with the gate off).
        stop_time: How long it takes to come to rest (s).
        stop_kind: The path it slows along: ``"plan"``, ``"command"``, ``"line"``, ``"rest"``,
            or ``"brake"`` (the plain brake).
    """

    status: int
    fallback: str
    osqp_status: str
    primary_status: str
    iterations: int
    solve_time: float
    update_time: float
    tick_time: float
    violation: float
    inaccurate: int
    rows_on: int
    rows_binding: int
    min_distance: float
    task_error: float
    conflicts: tuple[str, ...]
    pair_state: np.ndarray
    plan_age: float = np.inf
    plan_time: float = 0.0
    plan_wait: float = 0.0
    plan_delay: float = 0.0
    plans: int = 0
    planner_status: str = ""
    disturbance: float = 0.0
    command: str = ""
    stop_clearance: float = np.inf
    stop_time: float = 0.0
    stop_kind: str = ""

    def __getitem__(self, key: str) -> Any:
        if key not in _NAMES:
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self) -> Iterator[str]:
        return iter(_NAMES)

    def __len__(self) -> int:
        return len(_NAMES)

    def with_plan(self, tick_time: float, figures: PlanFigures) -> TickReport:
        """This report with a planning loop's call time (s) and :class:`PlanFigures`."""
        return replace(self, tick_time=tick_time, **figures._asdict())

    def as_dict(self) -> dict[str, Any]:
        """The report as a plain dict."""
        return {name: getattr(self, name) for name in _NAMES}


_NAMES = tuple(f.name for f in fields(TickReport))


#: The fields every tick sets (the report's without a default), as a NamedTuple's.
_TickFields = NamedTuple(
    "_TickFields", [(f.name, f.type) for f in fields(TickReport) if f.default is MISSING]
)


class TickFigures(_TickFields):
    """What a tick leaves, by keyword, for its :class:`TickReport` (made only when read).

    :class:`TickReport`'s fields without a default (``status`` ... ``pair_state``), the same
    names and units; :meth:`report` adds the rest.
    """

    __slots__ = ()

    def report(self, **rest: Any) -> TickReport:
        """The :class:`TickReport` of these figures (``pair_state`` copied) and ``rest``."""
        return TickReport(**self._replace(pair_state=self.pair_state.copy())._asdict(), **rest)


class PlanFigures(NamedTuple):
    """A planning loop's figures for its tick's report (:meth:`TickReport.with_plan`)."""

    plan_age: float = np.inf
    plan_time: float = 0.0
    plan_wait: float = 0.0
    plan_delay: float = 0.0
    plans: int = 0
    planner_status: str = ""


#: 0.2's name of :data:`SINGLE_STEP_FALLBACKS`, kept for one release (a DeprecationWarning).
__getattr__ = renamed(__name__, {"REACTIVE_FALLBACKS": "SINGLE_STEP_FALLBACKS"})
