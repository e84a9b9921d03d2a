"""The scenario registry: every scenario is data, one :class:`Scenario` each.

Use :func:`get` and :func:`names`; :func:`register` adds your own. The built-in scenarios are
registered by :mod:`.thesis` (the thesis's figures) and :mod:`.beyond` (past the thesis).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from avoidance.geometry import Obstacle, Point, Wall
from avoidance.paths import Clipped, Path, Sequence, thesis_reference
from robots.errors import InvalidParameter, UnknownRobot
from robots.loading import load

__all__ = ["Scenario", "UnknownScenario", "get", "names", "register"]


@dataclass(frozen=True)
class Scenario:
    """One runnable scenario.

    Attributes:
        name: Registry key (e.g. ``"fig4_5"``).
        robot: Robot name for :func:`robots.load`.
        path: The tool path (world, m), after the hold phase.
        walls: The obstacles (walls and spheres; the global methods and the thesis's local law
            take walls only).
        kp: Position gain (1/s^2) of the computed-torque loop.
        kv: Velocity gain (1/s); None means ``2 sqrt(kp)``.
        method: The method the thesis used for this figure.
        hold: Hold phase at the path start before the path (s).
        dt: Control period (s).
        points: Robot points kept clear; None means the tool point.
        branch: IK branch (None: the thesis's).
        q0: Initial configuration (None: the robot's home, q = 0 for the thesis arms).
        v0: Initial joint velocity (rad/s; None: at rest).
        figure: The thesis figure reproduced, if any.
        description: One line for listings.
        plot_unit: ``"m"`` or ``"in"``: how the thesis draws this scenario.
        tags: Free labels (``"thesis"``, ``"redundant"``...).
        task_axes: World axes of the tool the local controller tracks (None: all).
        settings: Tuning for the methods: one settings object (``LocalSettings``,
            ``SingleStepSettings``, ``OptimizeSettings``), a tuple of them (one per method), or
            None (every method's defaults); a method takes the one of its settings type
            (:meth:`settings_for`).
        update_step: Update step of the thesis-style local law (s).
        geometry: The URDF's collision geometry the on-line forms keep clear (``"collision"``,
            ``"capsules"`` or a tuple of names; their ``geometry=``), or None (the points only).
        self_collision: They keep it clear of itself too.
        orientation: The tool orientation the single-step form holds
            (:class:`~avoidance.terms.Orientation`), or None.
        tool_frame: The robot's tool frame (None: the catalogue's; for a URDF path, its last
            link).
    """

    name: str
    robot: str
    path: Path
    walls: tuple[Obstacle, ...]
    kp: float
    kv: float | None = None
    method: str = "global-clip"
    hold: float = 2.0
    dt: float = 1e-3
    points: tuple[Point, ...] | None = None
    branch: str | None = None
    q0: tuple[float, ...] | None = None
    v0: tuple[float, ...] | None = None
    figure: str = ""
    description: str = ""
    plot_unit: str = "m"
    tags: tuple[str, ...] = field(default=())
    task_axes: tuple[int, ...] | None = None
    settings: Any = None
    update_step: float = 0.01
    geometry: str | tuple[str, ...] | None = None
    self_collision: bool = False
    orientation: Any = None
    tool_frame: str | None = None

    @property
    def duration(self) -> float:
        """Hold plus path (s)."""
        return self.hold + self.path.duration

    @property
    def loop(self) -> tuple[float, float]:
        """Start and end of the path after the hold (s)."""
        return self.hold, self.duration

    def load_robot(self) -> Any:
        """A fresh :class:`robots.Robot` of the scenario: ``robots.load(robot, ee_frame=...)``."""
        return load(self.robot, ee_frame=self.tool_frame)

    def reference(self) -> Sequence:
        """The whole Cartesian reference: hold at the path start, then the path."""
        return thesis_reference(self.path, self.hold)

    def settings_for(self, settings_type: type | None) -> Any:
        """The scenario's settings of ``settings_type``, or None."""
        if settings_type is None or self.settings is None:
            return None
        given = self.settings if isinstance(self.settings, tuple) else (self.settings,)
        return next((s for s in given if isinstance(s, settings_type)), None)

    def clipped_reference(self) -> Clipped:
        """The reference with its part inside the walls projected onto them (SPEC 6.3)."""
        return Clipped(self.reference(), [w for w in self.walls if isinstance(w, Wall)])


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
