"""The on-line avoidance controllers: the look-ahead form and the single-step form.

Both are built from the pieces of :mod:`avoidance.terms` on :mod:`avoidance.qp`, share their
setup (:mod:`.setup`), settings validator (:mod:`.settings`), fallback ladder (:mod:`.fallback`)
and tick report (:mod:`.report`).
"""

from avoidance.terms.nullspace import clearance_criterion
from controllers.online.local import LocalAvoidance, PlanMemory
from controllers.online.reactive import ReactiveAvoidance
from controllers.online.report import FALLBACKS, LEVEL, REACTIVE_FALLBACKS, TickReport
from controllers.online.settings import LocalSettings, ReactiveSettings
from controllers.online.setup import Setup, arm_limits

__all__ = [
    "FALLBACKS",
    "LEVEL",
    "REACTIVE_FALLBACKS",
    "LocalAvoidance",
    "LocalSettings",
    "PlanMemory",
    "ReactiveAvoidance",
    "ReactiveSettings",
    "Setup",
    "TickReport",
    "arm_limits",
    "clearance_criterion",
]
