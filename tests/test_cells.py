"""The work cells with the arm's own collision geometry (controllers/scenarios/cells.py).

Oracle: Pinocchio's own ``computeDistances`` over every collision geometry of the URDF against
the cell's solids (added to the geometry model as coal shapes), and its forward kinematics for
the tool's orientation, from the recorded joint positions.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

import controllers
import robots
from avoidance import InvalidParameter
from avoidance.terms import orientation_error
from controllers import scenarios


def _distances(robot, solids, q_rows) -> np.ndarray:
    """Per row of ``q_rows``, the smallest distance (m) of any URDF collision geometry of a
    moving link to any of ``solids`` (boxes), from Pinocchio's computeDistances."""
    gm = robot.collision_model.copy()
    added = []
    for box in solids:
        shape = coal.Box(*(2 * box.half_extents))
        placement = pin.SE3(np.asarray(box.rotation), np.asarray(box.center))
        added.append(gm.addGeometryObject(pin.GeometryObject(box.name, 0, placement, shape)))
    for g in range(len(gm.geometryObjects) - len(added)):
        if gm.geometryObjects[g].parentJoint != 0:
            for s in added:
                gm.addCollisionPair(pin.CollisionPair(g, s))
    data, gdata = robot.model.createData(), gm.createData()
    out = []
    for q in q_rows:
        pin.computeDistances(robot.model, data, gm, gdata, q)
        out.append(min(r.min_distance for r in gdata.distanceResults))
    return np.array(out)


@pytest.fixture(scope="module")
def panda_table():
    return scenarios.get("panda_table"), controllers.run("panda_table")


def test_panda_table_keeps_every_geometry_off_the_table_and_the_box(panda_table):
    sc, result = panda_table
    robot = robots.load(sc.robot)
    assert np.all(np.isfinite(result.tau))
    closest = _distances(robot, sc.walls, result.q[::4]).min()
    safety = sc.settings.safety_distance
    assert closest >= safety - 0.05e-3, f"{closest * 1e3:.3f} mm"
    assert result.metrics["min_geometry_clearance"] >= safety - 0.05e-3  # its own recomputation
    assert result.metrics["ticks_relaxed"] == 0 and result.metrics["ticks_brake"] == 0


def test_panda_table_holds_the_gripper_down(panda_table):
    sc, result = panda_table
    robot = robots.load(sc.robot)
    data, fid = robot.model.createData(), robot.frame_id(robot.ee_frame)
    t0, t1 = sc.loop
    worst = 0.0
    for t, q in zip(result.t, result.q, strict=True):
        if t0 <= t <= t1:
            pin.framesForwardKinematics(robot.model, data, q)
            z = data.oMf[fid].rotation[:, 2]
            worst = max(worst, float(np.degrees(np.arccos(np.clip(-z[2], -1.0, 1.0)))))
    assert worst < 1.0  # the gripper's axis within a degree of straight down
    e = orientation_error(data.oMf[fid].rotation, sc.orientation.at(t1))
    assert np.degrees(np.abs(e[:2])).max() < 1.0


def test_panda_table_goes_over_the_box_and_gets_behind_it(panda_table):
    sc, result = panda_table
    end = sc.path.end
    assert np.linalg.norm(result.ee[-1] - end) < 0.01  # the target behind the box, reached
    box = sc.walls[1]
    over = np.abs(result.ee[:, 1] - box.center[1]) < box.half_extents[1]
    assert result.ee[over, 2].min() > box.center[2] + box.half_extents[2]  # went over it


def test_a_cell_with_geometry_is_refused_by_the_look_ahead_qp_alone():
    with pytest.raises(InvalidParameter) as err:
        controllers.run("panda_table", "horizon")
    assert err.value.name == "method"
