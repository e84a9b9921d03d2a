"""A fake QP workspace for injecting solver faults through the controllers' ``workspace=``.

:class:`FaultyWorkspace` wraps the real :class:`~avoidance.qp.OsqpWorkspace` of one role (``"main"``
or ``"relaxed"``) and, while its ``fault`` is set, replaces what a solve returns: an error (as
a solver exception gives), a status of the test's choice, or anything a function of the real
result returns. ``factory(main=..., relaxed=...)`` gives the ``workspace=`` argument.
"""

from __future__ import annotations

from collections.abc import Callable

from avoidance.qp import OsqpWorkspace, SolveResult
from avoidance.qp.workspace import SOLVER_ERROR


def error(text: str = "injected fault") -> Callable[[SolveResult], SolveResult]:
    """A solve that raised: what ``OsqpWorkspace`` returns when its solver raises."""
    return lambda real: SolveResult(SOLVER_ERROR, None, None, 0, 0.0, 0.0, float("inf"), text)


def status(value: int) -> Callable[[SolveResult], SolveResult]:
    """The real solve, with its status replaced (e.g. 3, "primal infeasible")."""
    return lambda real: real._replace(status=value)


class FaultyWorkspace:
    """A real workspace whose solves a test can spoil (see the module docstring)."""

    made: list[FaultyWorkspace]

    def __init__(self, P, A, *, role: str = "main", fault=None, **settings) -> None:
        self.inner = OsqpWorkspace(P, A, role=role, **settings)
        self.role = role
        self.fault = fault
        self.solves = 0

    def update(self, q=None, l=None, u=None, Px=None, Ax=None) -> None:  # noqa: E741
        self.inner.update(q, l, u, Px, Ax)

    def warm_start(self, x=None, y=None) -> None:
        self.inner.warm_start(x, y)

    def update_settings(self, **settings) -> None:
        self.inner.update_settings(**settings)

    def solve(self) -> SolveResult:
        self.solves += 1
        real = self.inner.solve()
        return real if self.fault is None else self.fault(real)


def factory(**faults) -> Callable[..., FaultyWorkspace]:
    """A ``workspace=`` factory; ``faults`` by role; the workspaces made, by role, in ``.made``."""
    made: dict[str, FaultyWorkspace] = {}

    def make(P, A, *, role: str = "main", **settings) -> FaultyWorkspace:
        ws = FaultyWorkspace(P, A, role=role, fault=faults.get(role), **settings)
        made[role] = ws
        return ws

    make.made = made
    return make


def osqp_every_tick(form: type) -> dict:
    """``form``'s keyword arguments that make its tick run OSQP on every tick.

    By default a tick whose rows all hold at the cost's own minimum takes that and does not
    call OSQP (``SingleStepSettings.unconstrained_first``); a test that spoils OSQP's solves, or
    makes one run long, needs them called whether a row binds or not.
    """
    from dataclasses import replace

    from controllers import LocalAvoidance, LocalSettings, SingleStepSettings
    from controllers.online.settings import tick_settings

    if issubclass(form, LocalAvoidance):
        return {"tick_settings": replace(tick_settings(LocalSettings()), unconstrained_first=False)}
    return {"settings": SingleStepSettings(unconstrained_first=False)}
