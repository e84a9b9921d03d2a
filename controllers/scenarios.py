"""The scenario registry: every scenario is data, one :class:`Scenario` each.

The thesis's scenarios follow SPEC 6.2-6.3: the arm starts at rest at q = 0 (stretched), the
reference holds the path start for ``hold`` s while computed torque pulls the arm there, then one
loop of the path. Fields SPEC marks as reconstructed (direction of travel, hold time, the avoided
path) are parameters here.

Use :func:`get` and :func:`names`; :func:`register` adds your own.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from avoidance.geometry import Point, Wall
from avoidance.paths import Circle, Clipped, Path, Polygon, Sequence, thesis_reference
from robots.errors import InvalidParameter, UnknownRobot

__all__ = ["Scenario", "get", "names", "register"]


@dataclass(frozen=True)
class Scenario:
    """One runnable scenario.

    Attributes:
        name: Registry key (e.g. ``"fig4_5"``).
        robot: Robot name for :func:`robots.load`.
        path: The tool path (world, m), after the hold phase.
        walls: Half-space obstacles.
        kp: Position gain (1/s^2) of the computed-torque loop.
        kv: Velocity gain (1/s); None means ``2 sqrt(kp)``.
        method: The method the thesis used for this figure.
        hold: Hold phase at the path start before the path (s).
        dt: Control period (s).
        points: Robot points kept clear; None means the tool point.
        branch: IK branch (None: the thesis's).
        q0: Initial configuration (None: the robot's home, q = 0 for the thesis arms).
        figure: The thesis figure reproduced, if any.
        description: One line for listings.
        plot_unit: ``"m"`` or ``"in"``: how the thesis draws this scenario.
    """

    name: str
    robot: str
    path: Path
    walls: tuple[Wall, ...]
    kp: float
    kv: float | None = None
    method: str = "global-clip"
    hold: float = 2.0
    dt: float = 1e-3
    points: tuple[Point, ...] | None = None
    branch: str | None = None
    q0: tuple[float, ...] | None = None
    figure: str = ""
    description: str = ""
    plot_unit: str = "m"
    tags: tuple[str, ...] = field(default=())

    @property
    def duration(self) -> float:
        """Hold plus path (s)."""
        return self.hold + self.path.duration

    @property
    def loop(self) -> tuple[float, float]:
        """Start and end of the path after the hold (s)."""
        return self.hold, self.duration

    def reference(self) -> Sequence:
        """The whole Cartesian reference: hold at the path start, then the path."""
        return thesis_reference(self.path, self.hold)

    def clipped_reference(self) -> Clipped:
        """The reference with its part inside the walls projected onto them (SPEC 6.3)."""
        return Clipped(self.reference(), self.walls)


_REGISTRY: dict[str, Scenario] = {}


def register(scenario: Scenario, *, replace: bool = False) -> Scenario:
    """Add ``scenario`` to the registry (``replace=True`` to overwrite a name)."""
    if not isinstance(scenario, Scenario):
        raise InvalidParameter("scenario", scenario, "a controllers.scenarios.Scenario")
    if scenario.name in _REGISTRY and not replace:
        raise InvalidParameter("scenario.name", scenario.name, "a name not yet registered")
    _REGISTRY[scenario.name] = scenario
    return scenario


def names() -> list[str]:
    """Every registered scenario name."""
    return list(_REGISTRY)


def get(name: str) -> Scenario:
    """The scenario called ``name``; raises :class:`UnknownScenario` listing the names."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise UnknownScenario(str(name), names()) from None


class UnknownScenario(UnknownRobot):
    """A scenario name that is not registered (``name``, ``available``)."""

    def __init__(self, name: str, available: list[str]) -> None:
        super().__init__(name, available)
        self.args = (f"unknown scenario {name!r}; available: {', '.join(available)}",)


# ----------------------------------------------------------------------------- the thesis
THESIS_WALL = Wall((1.0, 0.0, 0.0), 0.3, name="virtual wall x = 0.3 m")
#: Fig 4.5 / 4.7 circle: centre (0.5, 0) m, radius 0.25 m, 8 rad/s, from (0.75, 0), CCW.
PLANAR_CIRCLE = Circle((0.5, 0.0, 0.0), 0.25, 8.0)
#: Fig 4.6 / 4.8 diamond: half-diagonal 0.3 m (side 0.4243 m) at 0.1697 m/s, from (0.8, 0).
PLANAR_DIAMOND = Polygon(
    [(0.8, 0.0, 0.0), (0.5, 0.3, 0.0), (0.2, 0.0, 0.0), (0.5, -0.3, 0.0)], 0.12 * np.sqrt(2.0)
)

register(Scenario(
    "fig4_5", "planar_2link", PLANAR_CIRCLE, (THESIS_WALL,), kp=100.0, kv=20.0,
    method="global-clip", figure="4.5",
    description="planar arm, circle r = 0.25 m at 8 rad/s, wall x >= 0.3 m, global, Kp 100",
))  # fmt: skip
register(Scenario(
    "fig4_6", "planar_2link", PLANAR_DIAMOND, (THESIS_WALL,), kp=100.0, kv=20.0,
    method="global-clip", figure="4.6",
    description="planar arm, diamond (side 0.4243 m), 0.1697 m/s, wall x >= 0.3 m, global, Kp 100",
))  # fmt: skip
