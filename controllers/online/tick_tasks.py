"""What a single-step tick tracks, as typed values from its call down to the compiled fill.

- :class:`ToolTask`: the tool's position reference with its rates (the Cartesian PD task);
- :class:`JointTask`: a joint reference with its rates (a joint-space PD task);
- :class:`PathTask`: the controller's own reference path, sampled where the form needs it (the
  look-ahead along its knots, the single-step tick now);
- :class:`PlanAcceleration`: an acceleration to do as it is, a plan's with its tracking law
  already in it (:class:`~controllers.LocalAvoidance` hands its tick this): no PD term.

A call's arguments become a :class:`TickInputs` (its state and one task:
:meth:`~controllers.online.base.OnlineController.inputs`); the task goes unchanged to the
look-ahead's knots, a plan's request and the single-step tick's compiled fill
(:meth:`~controllers.SingleStepAvoidance.track` takes a tool, joint or plan task).
"""

from __future__ import annotations

from typing import NamedTuple, Union

import numpy as np

__all__ = [
    "JointTask",
    "PathTask",
    "PlanAcceleration",
    "ReferenceTask",
    "TickInputs",
    "TickTask",
    "ToolTask",
    "sampled",
]


class ToolTask(NamedTuple):
    """The tool's reference: ``x`` (m), ``xd`` (m/s), ``xdd`` (m/s^2), each (3,)."""

    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray


class JointTask(NamedTuple):
    """A joint reference: ``q`` (rad, (nq,)), ``v`` (rad/s, (nv,)), ``a`` (rad/s^2, (nv,))."""

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray


class PathTask(NamedTuple):
    """The controller's own ``reference`` path, sampled where the form needs it (no fields)."""


class PlanAcceleration(NamedTuple):
    """An acceleration to do as it is (rad/s^2, (nv,)): a plan's, its tracking law in it."""

    a: np.ndarray


#: What a single-step tick tracks.
TickTask = Union[ToolTask, JointTask, PlanAcceleration]  # noqa: UP007 (3.10's isinstance)
#: What a call asks a form to track.
ReferenceTask = Union[ToolTask, JointTask, PathTask]  # noqa: UP007


class TickInputs(NamedTuple):
    """A call's inputs, checked: the state (brought to now where it is late) and its task.

    Attributes:
        q: Configuration (rad), (nq,).
        v: Velocity (rad/s), (nv,).
        t: Time (s).
        task: What it tracks (:data:`ReferenceTask`).
    """

    q: np.ndarray
    v: np.ndarray
    t: float
    task: ReferenceTask


def sampled(task: ReferenceTask, reference, t: float) -> ToolTask | JointTask:
    """``task`` as a single-step tick takes it (a tool or joint task is itself).

    A :class:`PathTask` becomes the ``reference`` path's :class:`ToolTask` at ``t`` (s).
    """
    return ToolTask(*reference.sample(t)) if isinstance(task, PathTask) else task
