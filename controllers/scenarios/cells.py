"""Work cells: the arm's own collision geometry among the solids of a cell (issue 18's).

- ``panda_table``: the Panda reaches across a table, over a box standing on it, to a point
  behind the box, its gripper pointing down; every collision geometry of the URDF (the links'
  meshes, the hand, the finger boxes) is kept 5 mm off the table and the box, and off the arm's
  own links, by the single-step form.
- ``ur5_person``: the UR5's tool slides sideways while a person's forearm (a capsule) comes
  into its way at 0.5 m/s and stays there; the reference goes on through it, and every collision
  geometry of the arm is kept 1 cm off the forearm (and off the arm's own links) by the
  look-ahead form's tick.
- ``panda_shelf``: the Panda turns its gripper level (pointing along world +x) and reaches into a
  shelf compartment, boxes on five sides (bottom, top, both sides, back), every collision
  geometry kept 5 mm off the boards by the single-step form.
- ``panda_fold``: the Panda's reference leads the tool back into its own shoulder; the
  self-collision pairs keep every link 1 cm off the others (a controller without them folds the
  hand 14 mm into the arm).
"""

from __future__ import annotations

import numpy as np

from avoidance.motions import Ramp
from avoidance.paths import Line
from avoidance.shapes import Box, Capsule
from avoidance.terms.orientation import Orientation
from controllers.online.settings import LocalSettings, SingleStepSettings
from controllers.scenarios.registry import Scenario, register

__all__ = ["BOX_ON_TABLE", "FOREARM", "FOREARM_MOTION", "GRIPPER_DOWN", "GRIPPER_FORWARD", "SHELF"]
__all__ += ["TABLE"]

#: The Panda's tool at its home configuration (m).
PANDA_HOME_TOOL = np.array([0.30687090, 0.0, 0.48687565])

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
        method="single-step",
        hold=1.0,
        points=(),
        geometry="collision",
        self_collision=True,
        orientation=GRIPPER_DOWN,
        settings=SingleStepSettings(safety_distance=0.005),
        tags=("cell", "geometry"),
        description="Panda reaching across a table over a box to a point behind it, gripper "
        "down, every URDF collision geometry kept 5 mm off",
    )
)

#: The shelf compartment: its opening at x = 0.45 m, 0.28 m deep, 0.33 m wide, 0.30 m high from
#: z = 0.33 m; boards 2 cm thick (an arm blind to the boards puts its link 5 7.6 mm into the
#: left side).
SHELF_OPENING, SHELF_DEPTH, SHELF_WIDTH, SHELF_FLOOR, SHELF_HEIGHT = 0.45, 0.28, 0.33, 0.33, 0.30
_HALF_BOARD = 0.01


def _shelf() -> tuple[Box, ...]:
    """The compartment's five boards."""
    t, d, w, h = _HALF_BOARD, SHELF_DEPTH / 2, SHELF_WIDTH / 2, SHELF_HEIGHT / 2
    cx, cz = SHELF_OPENING + d, SHELF_FLOOR + h
    return (
        Box((cx, 0.0, SHELF_FLOOR - t), (d, w + 2 * t, t), name="shelf bottom"),
        Box((cx, 0.0, SHELF_FLOOR + SHELF_HEIGHT + t), (d, w + 2 * t, t), name="shelf top"),
        Box((cx, -w - t, cz), (d, t, h), name="shelf left side"),
        Box((cx, w + t, cz), (d, t, h), name="shelf right side"),
        Box(
            (SHELF_OPENING + SHELF_DEPTH + t, 0.0, cz), (t, w + 2 * t, h + 2 * t), name="shelf back"
        ),
    )


SHELF = _shelf()
#: The gripper level, its z axis along world +x (its fingers' axis along world y).
GRIPPER_FORWARD = Orientation(
    np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]), scale=1.0
)

register(
    Scenario(
        "panda_shelf",
        "panda",
        Line(
            PANDA_HOME_TOOL,
            (SHELF_OPENING + SHELF_DEPTH - 0.06, 0.0, SHELF_FLOOR + SHELF_HEIGHT / 2),
            3.0,
        ),
        SHELF,
        kp=100.0,
        method="single-step",
        hold=2.0,
        points=(),
        geometry="collision",
        self_collision=True,
        orientation=GRIPPER_FORWARD,
        settings=SingleStepSettings(safety_distance=0.005),
        tags=("cell", "geometry"),
        description="Panda turning its gripper level and reaching 22 cm into a shelf compartment "
        "(boards on five sides), every URDF collision geometry kept 5 mm off",
    )
)

#: The UR5's start (rad) and its tool there (m).
UR5_START = (0.0, -1.2, 1.6, -1.97, -1.57, 0.0)
UR5_TOOL = np.array([0.60987265, 0.10921554, 0.25015095])


#: The forearm's displacement (m): 0.6 m to the side, then in at 0.5 m/s from 1.2 s to 1.8 s,
#: then still.
FOREARM_MOTION = Ramp((0.0, 0.6, 0.0), (0.0, 0.3, 0.0), 1.2, 1.8)


#: A person's forearm: a vertical capsule 40 cm long, 5 cm thick, in front of the UR5's tool.
FOREARM = Capsule(
    UR5_TOOL + np.array([0.05, 0.0, -0.2]),
    UR5_TOOL + np.array([0.05, 0.0, 0.2]),
    0.05,
    motion=FOREARM_MOTION,
    name="forearm",
)

register(
    Scenario(
        "ur5_person",
        "ur5",
        Line(UR5_TOOL, UR5_TOOL + np.array([0.0, 0.35, 0.0]), 2.0),
        (FOREARM,),
        kp=100.0,
        method="local",
        hold=1.0,
        q0=UR5_START,
        points=(),
        geometry="collision",
        self_collision=True,
        settings=LocalSettings(safety_distance=0.01),
        tags=("cell", "geometry", "moving"),
        description="UR5 sliding its tool sideways while a forearm comes into its way at 0.5 m/s, "
        "every URDF collision geometry kept 1 cm off",
    )
)

register(
    Scenario(
        "panda_fold",
        "panda",
        Line(PANDA_HOME_TOOL, (0.05, 0.0, 0.35), 1.5),
        (),
        kp=100.0,
        method="local",
        hold=0.5,
        points=(),
        geometry="collision",
        self_collision=True,
        settings=LocalSettings(safety_distance=0.01),
        tags=("cell", "geometry", "self-collision"),
        description="Panda, the reference leads the tool back into its own shoulder, every link "
        "kept 1 cm off the others",
    )
)
