"""What a single-step tick tracks, as typed values from its call down to the compiled fill.

- :class:`ToolTask`: the tool's position reference with its rates (the Cartesian PD task);
- :class:`JointTask`: a joint reference with its rates (a joint-space PD task);
- :class:`PlanAcceleration`: an acceleration to do as it is, a plan's with its tracking law
  already in it (:class:`~controllers.LocalAvoidance` hands its tick this): no PD term.

:meth:`~controllers.ReactiveAvoidance.torque` builds the first two from its arguments;
:meth:`~controllers.ReactiveAvoidance.track` takes any of them.
"""

from __future__ import annotations

from typing import NamedTuple, Union

import numpy as np

__all__ = ["JointTask", "PlanAcceleration", "TickTask", "ToolTask"]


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


class PlanAcceleration(NamedTuple):
    """An acceleration to do as it is (rad/s^2, (nv,)): a plan's, its tracking law in it."""

    a: np.ndarray


TickTask = Union[ToolTask, JointTask, PlanAcceleration]  # noqa: UP007 (3.10's isinstance)
