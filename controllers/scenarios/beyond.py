"""Scenarios beyond the thesis: redundancy, a moving wall, a ball; the thesis arms and the Panda."""

from __future__ import annotations

from avoidance.geometry import Point, Sphere, Wall
from avoidance.motions import Ramp
from avoidance.paths import Circle
from controllers.scenarios.registry import Scenario, register
from controllers.scenarios.thesis import PLANAR_CIRCLE
from robots.analytic import INCH

__all__ = ["CRS_YZ_CIRCLE", "MOVING_WALL"]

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


#: The thesis's conclusion as a number: a wall that advances from x = 0.25 m to 0.35 m during the
#: Fig 4.7 loop. The global plan, made for the wall where it is at t = 0, runs into it; the local
#: QP, which sees the wall move (its velocity and acceleration are in the barrier rows), does not.
#: Its offset (m) is 0.25 until the loop starts at 2 s, then advances along a smoothstep (zero
#: speed at both ends) to 0.35 m at the loop's end.
MOVING_WALL = Wall(
    (1.0, 0.0, 0.0),
    Ramp(0.25, 0.35, 2.0, 2.0 + PLANAR_CIRCLE.duration, smooth=True),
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
