"""Work cells: the arm's own collision geometry among the solids of a cell (issue 18's).

- ``panda_table``: the Panda reaches across a table, over a box standing on it, to a point
  behind the box, its gripper pointing down; every collision geometry of the URDF (the links'
  meshes, the hand, the finger boxes) is kept 5 mm off the table and the box, and off the arm's
  own links, by the single-step form.
"""

from __future__ import annotations

import numpy as np

from avoidance.paths import Line
from avoidance.shapes import Box
from avoidance.terms.orientation import Orientation
from controllers.online.settings import ReactiveSettings
from controllers.scenarios.registry import Scenario, register

__all__ = ["BOX_ON_TABLE", "GRIPPER_DOWN", "TABLE"]

#: A table in front of the Panda, its top at z = 0.17 m.
TABLE = Box((0.5, 0.0, 0.15), (0.35, 0.45, 0.02), name="table")
#: A box standing on it, 12 cm high, in the tool's way.
BOX_ON_TABLE = Box((0.45, 0.0, 0.23), (0.05, 0.08, 0.06), name="box on the table")
#: The gripper's z axis along world -z, free to turn about it.
GRIPPER_DOWN = Orientation(np.diag([1.0, -1.0, -1.0]), weights=(1.0, 1.0, 0.0), scale=0.3)

register(
    Scenario(
        "panda_table",
        "panda",
        Line((0.30, -0.25, 0.35), (0.55, 0.25, 0.25), 2.5),
        (TABLE, BOX_ON_TABLE),
        kp=100.0,
        method="reactive",
        hold=1.0,
        points=(),
        geometry="collision",
        self_collision=True,
        orientation=GRIPPER_DOWN,
        settings=ReactiveSettings(safety_distance=0.005),
        tags=("cell", "geometry"),
        description="Panda reaching across a table over a box to a point behind it, gripper "
        "down, every URDF collision geometry kept 5 mm off",
    )
)
