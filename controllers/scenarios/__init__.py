"""The scenarios: every one is data, a :class:`Scenario` in one registry.

``controllers.scenarios.get(name)``, ``names()``, ``register(Scenario(...))``. The thesis's
figures (:mod:`.thesis`), the scenarios beyond it (:mod:`.beyond`) and the work cells with the
arm's own collision geometry (:mod:`.cells`) are registered on import.
"""

from controllers.scenarios import beyond, cells, thesis
from controllers.scenarios.beyond import CRS_YZ_CIRCLE, MOVING_WALL
from controllers.scenarios.registry import Scenario, UnknownScenario, get, names, register
from controllers.scenarios.thesis import (
    CRS_CIRCLE,
    CRS_WALL,
    PLANAR_CIRCLE,
    PLANAR_DIAMOND,
    THESIS_WALL,
)

__all__ = [
    "CRS_CIRCLE",
    "CRS_WALL",
    "CRS_YZ_CIRCLE",
    "MOVING_WALL",
    "PLANAR_CIRCLE",
    "PLANAR_DIAMOND",
    "THESIS_WALL",
    "Scenario",
    "UnknownScenario",
    "beyond",
    "cells",
    "get",
    "names",
    "register",
    "thesis",
]
