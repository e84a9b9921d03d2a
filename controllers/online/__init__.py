"""The on-line avoidance controllers, one folder a form, on shared parts.

- :mod:`.single_step`: :class:`SingleStepAvoidance`, one QP on this tick's accelerations, and its
  safety gate;
- :mod:`.horizon`: the look-ahead QP over a horizon of knots
  (:class:`~controllers.online.horizon.qp.HorizonAvoidance`), the planner of the two-rate form;
- :mod:`.two_rate`: :class:`LocalAvoidance`, look-ahead plans made beside the loop and tracked
  every tick by the single-step tick.

Shared by them: the setup (:mod:`.setup`), settings (:mod:`.settings`), base class
(:mod:`.base`), fallback ladder (:mod:`.fallback`), tick report (:mod:`.report`), the tick's
task values (:mod:`.tick_tasks`), the point frames (:mod:`.frames`), the disturbance observer
(:mod:`.observer`), the late state's predictor (:mod:`.predictor`) and the tick's solver
(:mod:`.solver`). They are built from the pieces of :mod:`avoidance.terms` on
:mod:`avoidance.qp`.
"""

from avoidance.terms.nullspace import clearance_criterion
from controllers.online.horizon.plan import JointPlan
from controllers.online.horizon.qp import PlanMemory
from controllers.online.report import FALLBACKS, LEVEL, SINGLE_STEP_FALLBACKS, TickReport
from controllers.online.settings import LocalSettings, SingleStepSettings, tick_settings
from controllers.online.setup import Setup, arm_limits
from controllers.online.single_step.controller import SingleStepAvoidance
from controllers.online.two_rate.controller import LocalAvoidance
from controllers.online.two_rate.planners import MODES as PLANNER_MODES
from robots.moved import renamed

__all__ = [
    "FALLBACKS",
    "LEVEL",
    "PLANNER_MODES",
    "SINGLE_STEP_FALLBACKS",
    "JointPlan",
    "LocalAvoidance",
    "LocalSettings",
    "PlanMemory",
    "Setup",
    "SingleStepAvoidance",
    "SingleStepSettings",
    "TickReport",
    "arm_limits",
    "clearance_criterion",
    "tick_settings",
]

#: The single-step form's names before 0.3, and their names now.
RENAMED = {
    "ReactiveAvoidance": "SingleStepAvoidance",
    "ReactiveSettings": "SingleStepSettings",
    "REACTIVE_FALLBACKS": "SINGLE_STEP_FALLBACKS",
}

#: Names these packages gave before 0.3 that are baselines now, and where they live.
_BASELINES = {"HorizonAvoidance": "controllers.online.horizon.qp"}


def baseline(name: str, package: str):
    """The baseline ``name`` that ``package`` used to export, with a :class:`FutureWarning`.

    ``HorizonAvoidance``, the look-ahead QP solved every tick, is the two-rate form's planner;
    alone it goes into the wall on straight moves where its QP stalls, so it is no longer one
    of the controllers (``armguard list --methods`` marks its method a baseline).
    """
    if name not in _BASELINES:
        raise AttributeError(f"module {package!r} has no attribute {name!r}")
    import importlib
    import warnings

    where = _BASELINES[name]
    warnings.warn(
        f"{package}.{name} is a baseline since armguard 0.3, not a controller that holds the "
        f"wall: import it from {where}",
        FutureWarning,
        stacklevel=3,
    )
    return getattr(importlib.import_module(where), name)


#: 0.2's names of the single-step form (``ReactiveAvoidance``...), kept for one release (a
#: DeprecationWarning); ``HorizonAvoidance`` with a FutureWarning (:func:`baseline`).
__getattr__ = renamed(
    __name__, RENAMED, otherwise=lambda name: baseline(name, "controllers.online")
)
