"""The on-line avoidance controllers: look-ahead, its planner, and the single-step form.

:class:`LocalAvoidance` makes look-ahead plans beside the loop and tracks them every tick;
:class:`HorizonAvoidance` is its planner, also usable as a controller that plans every tick
(0.1's look-ahead form); :class:`ReactiveAvoidance` is the single-step form.

Both are built from the pieces of :mod:`avoidance.terms` on :mod:`avoidance.qp`, share their
setup (:mod:`.setup`), settings validator (:mod:`.settings`), fallback ladder (:mod:`.fallback`)
and tick report (:mod:`.report`).
"""

from avoidance.terms.nullspace import clearance_criterion
from controllers.online.horizon_qp import HorizonAvoidance, PlanMemory
from controllers.online.local import LocalAvoidance, tick_settings
from controllers.online.plan import JointPlan
from controllers.online.planners import MODES as PLANNER_MODES
from controllers.online.reactive import ReactiveAvoidance
from controllers.online.report import FALLBACKS, LEVEL, REACTIVE_FALLBACKS, TickReport
from controllers.online.settings import LocalSettings, ReactiveSettings
from controllers.online.setup import Setup, arm_limits

__all__ = [
    "FALLBACKS",
    "LEVEL",
    "PLANNER_MODES",
    "REACTIVE_FALLBACKS",
    "HorizonAvoidance",
    "JointPlan",
    "LocalAvoidance",
    "LocalSettings",
    "PlanMemory",
    "ReactiveAvoidance",
    "ReactiveSettings",
    "Setup",
    "TickReport",
    "arm_limits",
    "clearance_criterion",
    "tick_settings",
]
