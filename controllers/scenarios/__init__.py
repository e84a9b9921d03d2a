"""The scenarios: every one is data, a :class:`Scenario` in one registry.

``controllers.scenarios.get(name)``, ``names()``, ``register(Scenario(...))``. The thesis's
figures (:mod:`.thesis`) and the scenarios beyond it (:mod:`.beyond`) are registered on import.
"""

from controllers.scenarios import beyond, thesis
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
    "get",
    "names",
    "register",
    "thesis",
]
