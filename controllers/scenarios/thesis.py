"""The thesis's scenarios (SPEC 6.2-6.3): Figs 4.5 to 4.8 (planar arm) and 4.12 (CRS arm).

The arm starts at rest at q = 0 (stretched), the reference holds the path start for ``hold`` s
while computed torque pulls the arm there, then one loop of the path. Fields SPEC marks as
reconstructed (direction of travel, hold time, the avoided path) are parameters here.
"""

from __future__ import annotations

import numpy as np

from avoidance.geometry import Wall
from avoidance.paths import Circle, Polygon
from controllers.scenarios.registry import Scenario, register
from robots.analytic import INCH

__all__ = ["CRS_CIRCLE", "CRS_WALL", "PLANAR_CIRCLE", "PLANAR_DIAMOND", "THESIS_WALL"]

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
