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

from avoidance.geometry import Obstacle, Point, Sphere, Wall
from avoidance.paths import Circle, Clipped, Path, Polygon, Sequence, thesis_reference
from controllers.local_avoidance import LocalSettings
from robots.analytic import INCH
from robots.errors import InvalidParameter, UnknownRobot

__all__ = ["Scenario", "get", "names", "register"]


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
        figure: The thesis figure reproduced, if any.
        description: One line for listings.
        plot_unit: ``"m"`` or ``"in"``: how the thesis draws this scenario.
        tags: Free labels (``"thesis"``, ``"redundant"``...).
        task_axes: World axes of the tool the local controller tracks (None: all).
        settings: Tuning of the local controller (None: :class:`LocalSettings` defaults).
        update_step: Update step of the thesis-style local law (s).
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
    figure: str = ""
    description: str = ""
    plot_unit: str = "m"
    tags: tuple[str, ...] = field(default=())
    task_axes: tuple[int, ...] | None = None
    settings: LocalSettings | None = None
    update_step: float = 0.01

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


# ----------------------------------------------------------------------------- the thesis
THESIS_WALL = Wall((1.0, 0.0, 0.0), 0.3, name="virtual wall x = 0.3 m")
#: Fig 4.5 / 4.7 circle: centre (0.5, 0) m, radius 0.25 m, 8 rad/s, from (0.75, 0), CCW.
PLANAR_CIRCLE = Circle((0.5, 0.0, 0.0), 0.25, 8.0)
#: Fig 4.6 / 4.8 diamond: half-diagonal 0.3 m (side 0.4243 m) at 0.1697 m/s, from (0.8, 0).
PLANAR_DIAMOND = Polygon(
    [(0.8, 0.0, 0.0), (0.5, 0.3, 0.0), (0.2, 0.0, 0.0), (0.5, -0.3, 0.0)], 0.12 * np.sqrt(2.0)
)

register(
    Scenario(
        "fig4_5",
        "planar_2link",
        PLANAR_CIRCLE,
        (THESIS_WALL,),
        kp=100.0,
        kv=20.0,
        method="global-clip",
        figure="4.5",
        description="planar arm, circle r = 0.25 m at 8 rad/s, wall x >= 0.3 m, global, Kp 100",
    )
)
register(
    Scenario(
        "fig4_6",
        "planar_2link",
        PLANAR_DIAMOND,
        (THESIS_WALL,),
        kp=100.0,
        kv=20.0,
        method="global-clip",
        figure="4.6",
        description=(
            "planar arm, diamond (side 0.4243 m), 0.1697 m/s, wall x >= 0.3 m, global, Kp 100"
        ),
    )
)
register(
    Scenario(
        "fig4_7",
        "planar_2link",
        PLANAR_CIRCLE,
        (THESIS_WALL,),
        kp=95.0,
        kv=19.5,
        method="local",
        figure="4.7",
        tags=("thesis",),
        description="planar arm, circle r = 0.25 m at 8 rad/s, wall x >= 0.3 m, local, Kp 95",
    )
)
register(
    Scenario(
        "fig4_8",
        "planar_2link",
        PLANAR_DIAMOND,
        (THESIS_WALL,),
        kp=35.0,
        kv=11.83,
        method="local",
        figure="4.8",
        tags=("thesis",),
        description=(
            "planar arm, diamond (side 0.4243 m), 0.1697 m/s, wall x >= 0.3 m, local, Kp 35"
        ),
    )
)
#: Fig 4.12: centre (7, 0, 5) in in the floor frame, radius 2.5 in, z = 5 in plane, 6 rad/s.
CRS_CIRCLE = Circle((7.0 * INCH, 0.0, 5.0 * INCH), 2.5 * INCH, 6.0)
CRS_WALL = Wall((1.0, 0.0, 0.0), 5.0 * INCH, name="virtual wall x = 5 in")
register(
    Scenario(
        "fig4_12",
        "crs_3dof",
        CRS_CIRCLE,
        (CRS_WALL,),
        kp=45.0,
        kv=13.42,
        method="local",
        figure="4.12",
        plot_unit="in",
        branch="elbow_up",
        tags=("thesis",),
        description=(
            "CRS arm, circle r = 2.5 in in z = 5 in at 6 rad/s, wall x >= 5 in, local, Kp 45"
        ),
    )
)

# ----------------------------------------------------------------------------- beyond the thesis
#: The CRS arm with a 2-D task: the tool's (y, z) follow a vertical circle in the plane x = 7 in
#: that the wall x >= 6.5 in runs next to; x is free, so the arm has one redundant DOF, and
#: gradient projection spends it on pushing the tool and the elbow off the wall.
CRS_YZ_CIRCLE = Circle(
    (7.0 * INCH, 0.0, 6.0 * INCH), 2.0 * INCH, 3.0, axes=((0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
)
register(
    Scenario(
        "crs_redundant",
        "crs_3dof",
        CRS_YZ_CIRCLE,
        (Wall((1.0, 0.0, 0.0), 6.5 * INCH, name="wall x = 6.5 in"),),
        kp=45.0,
        kv=13.42,
        method="local",
        plot_unit="in",
        branch="elbow_up",
        task_axes=(1, 2),
        points=(Point("tool"), Point("elbow")),
        tags=("redundant",),
        description="CRS arm, 2-D task (tool y, z) on a vertical circle next to a wall, gradient "
        "projection on the free x",
    )
)
#: The Panda (7 DOF) with its tool on a vertical circle in front of it and a wall behind its
#: elbow: the elbow and the wrist are checked; gradient projection moves them off the wall in
#: the arm's self-motion while the tool tracks.
register(
    Scenario(
        "panda_wall",
        "panda",
        Circle((0.35, 0.0, 0.45), 0.1, 3.0, axes=((0.0, 1.0, 0.0), (0.0, 0.0, 1.0))),
        (Wall((1.0, 0.0, 0.0), -0.2, name="wall x = -0.2 m behind the arm"),),
        kp=100.0,
        method="local",
        hold=1.0,
        tags=("redundant",),
        points=(Point("panda_hand_tcp"), Point("panda_link4"), Point("panda_link6")),
        description="Panda, tool on a vertical circle, wall behind the elbow, elbow and wrist "
        "checked",
    )
)


def _advancing_offset(t: float) -> float:
    """The offset (m) of the moving wall at time ``t`` (s).

    0.25 until the loop starts, then a smooth advance to 0.35 m over the loop (smoothstep, zero
    speed at both ends), then 0.35.
    """
    u = min(max((t - 2.0) / PLANAR_CIRCLE.duration, 0.0), 1.0)
    return 0.25 + 0.1 * u * u * (3.0 - 2.0 * u)


def _advancing_rate(t: float) -> float:
    """Its speed (m/s)."""
    T = PLANAR_CIRCLE.duration
    u = (t - 2.0) / T
    return 0.0 if not 0.0 < u < 1.0 else 0.1 * 6.0 * u * (1.0 - u) / T


#: The thesis's conclusion as a number: a wall that advances from x = 0.25 m to 0.35 m during the
#: Fig 4.7 loop. The global plan, made for the wall where it is at t = 0, runs into it; the local
#: QP, which sees the wall move (its velocity and acceleration are in the barrier rows), does not.
MOVING_WALL = Wall(
    (1.0, 0.0, 0.0),
    _advancing_offset,
    rate=_advancing_rate,
    name="wall advancing from x = 0.25 to 0.35 m",
)
register(
    Scenario(
        "moving_wall",
        "planar_2link",
        PLANAR_CIRCLE,
        (MOVING_WALL,),
        kp=95.0,
        kv=19.5,
        method="local",
        tags=("moving",),
        description="planar arm, Fig 4.7 circle, the wall advances from x = 0.25 to 0.35 m during "
        "the loop",
    )
)
#: A ball on the Fig 4.7 circle, the whole arm checked: the tool and both links (as capsules:
#: their end points and middles with a radius).
register(
    Scenario(
        "sphere_obstacle",
        "planar_2link",
        PLANAR_CIRCLE,
        (Sphere((0.5, 0.25, 0.0), 0.05, name="ball r = 5 cm on the circle"),),
        kp=95.0,
        kv=19.5,
        method="local",
        tags=("sphere",),
        points=(
            Point("tool", radius=0.01),
            Point("link2", radius=0.02),
            Point("link2", (0.5, 0.0, 0.0), 0.02),
            Point("link1", (0.5, 0.0, 0.0), 0.02),
        ),
        description="planar arm, Fig 4.7 circle with a ball on it, tool and links checked",
    )
)
