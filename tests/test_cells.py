"""The work cells with the arm's own collision geometry (controllers/scenarios/cells.py).

Oracle: Pinocchio's own ``computeDistances`` over every collision geometry of the URDF against
the cell's solids (added to the geometry model as coal shapes), and its forward kinematics for
the tool's orientation, from the recorded joint positions.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from coal_oracle import solid_distances

import controllers
import robots
from avoidance import InvalidParameter
from avoidance.terms import orientation_error
from controllers import scenarios
from controllers.viz import plots


@pytest.fixture(scope="module")
def panda_table():
    return scenarios.get("panda_table"), controllers.run("panda_table")


def test_panda_table_keeps_every_geometry_off_the_table_and_the_box(panda_table):
    sc, result = panda_table
    robot = robots.load(sc.robot)
    assert np.all(np.isfinite(result.tau))
    closest = solid_distances(robot, sc.walls, result.q[::4], result.t[::4]).min()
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


def test_ur5_person_keeps_the_arm_off_a_forearm_coming_in():
    sc = scenarios.get("ur5_person")
    result = controllers.run("ur5_person")
    robot = robots.load(sc.robot)
    assert np.all(np.isfinite(result.tau))
    closest = solid_distances(robot, sc.walls, result.q[::4], result.t[::4]).min()
    assert closest >= sc.settings.safety_distance - 0.05e-3, f"{closest * 1e3:.3f} mm"
    assert result.metrics["ticks_relaxed"] == 0 and result.metrics["ticks_brake"] == 0
    # the forearm did come into the tool's way: the tool stopped short of its reference
    end = sc.path.end
    assert end[1] - result.ee[-1, 1] > 0.05


def _self_distances(robot, q_rows) -> np.ndarray:
    """Per row, the smallest distance (m) between URDF geometries on links that are neither the
    same nor parent and child and that do not touch at the neutral configuration, from
    Pinocchio's computeDistances."""
    gm = robot.collision_model.copy()
    gm.removeAllCollisionPairs()  # the model's own (self-collision) pairs are not asked here
    parents = robot.model.parents
    objects = gm.geometryObjects
    for i in range(len(objects)):
        for k in range(i + 1, len(objects)):
            a, b = objects[i].parentJoint, objects[k].parentJoint
            if a != b and parents[a] != b and parents[b] != a:
                gm.addCollisionPair(pin.CollisionPair(i, k))
    data, gdata = robot.model.createData(), gm.createData()
    pin.computeDistances(robot.model, data, gm, gdata, pin.neutral(robot.model))
    apart = np.array([r.min_distance > 0.0 for r in gdata.distanceResults])
    out = []
    for q in q_rows:
        pin.computeDistances(robot.model, data, gm, gdata, q)
        out.append(
            min(
                r.min_distance for r, keep in zip(gdata.distanceResults, apart, strict=True) if keep
            )
        )
    return np.array(out)


def test_panda_fold_keeps_the_links_off_each_other():
    sc = scenarios.get("panda_fold")
    robot = robots.load(sc.robot)
    result = controllers.run("panda_fold")
    assert np.all(np.isfinite(result.tau))
    closest = _self_distances(robot, result.q[::4]).min()
    assert closest >= sc.settings.safety_distance - 0.05e-3, f"{closest * 1e3:.3f} mm"
    assert result.metrics["ticks_relaxed"] == 0 and result.metrics["ticks_brake"] == 0
    # without the self-collision pairs the hand goes into the arm
    blind = controllers.run(replace(sc, geometry=None, self_collision=False, settings=None))
    assert _self_distances(robot, blind.q[::8]).min() < 0.0


def test_a_cells_figures_show_the_geometrys_clearance(panda_table, tmp_path):
    sc, result = panda_table
    drawn = []
    original = plots._geometry_clearances

    def spy(ax, robot, scenario, res):
        original(ax, robot, scenario, res)
        drawn.extend(line.get_label() for line in ax.get_lines())
        lowest = min(
            line.get_ydata().min() for line in ax.get_lines() if "geometry" in line.get_label()
        )
        drawn.append(lowest)

    plots._geometry_clearances = spy
    try:
        paths = plots.save_figures(robots.load(sc.robot), sc, result, tmp_path)
    finally:
        plots._geometry_clearances = original
    assert all(p.stat().st_size > 10_000 for p in paths)
    assert "geometry - box on the table" in drawn and "geometry - its own links" in drawn
    assert drawn[-1] == pytest.approx(result.metrics["min_geometry_clearance"] * 1e3, abs=1e-6)


def _orientation_errors(robot, result, orientation, window) -> np.ndarray:
    """The weighted orientation error (rad) at every recorded state in ``window``, from
    Pinocchio's forward kinematics."""
    data, fid = robot.model.createData(), robot.frame_id(robot.ee_frame)
    out = []
    for t, q in zip(result.t, result.q, strict=True):
        if window[0] <= t <= window[1]:
            pin.framesForwardKinematics(robot.model, data, q)
            R = data.oMf[fid].rotation
            out.append(np.linalg.norm(orientation.weights * pin.log3(R.T @ orientation.at(t))))
    return np.array(out)


def test_panda_shelf_reaches_in_level_with_every_geometry_off_the_boards():
    sc = scenarios.get("panda_shelf")
    robot = robots.load(sc.robot)
    result = controllers.run(sc)
    assert np.all(np.isfinite(result.tau))
    closest = solid_distances(robot, sc.walls, result.q[::4], result.t[::4]).min()
    assert closest >= sc.settings.safety_distance - 0.05e-3, f"{closest * 1e3:.3f} mm"
    assert result.metrics["solver_failures"] == 0
    assert np.degrees(_orientation_errors(robot, result, sc.orientation, sc.loop).max()) < 1.0
    # the tool ends inside the compartment, 22 cm deep, near its target
    assert np.linalg.norm(result.ee[-1] - sc.path.end) < 0.02
    back = next(b for b in sc.walls if b.name == "shelf back")
    assert sc.path.end[0] > 0.45 + 0.2 and result.ee[-1, 0] < back.center[0]
    # an arm that does not see the boards puts its wrist into one
    blind = controllers.run(replace(sc, geometry=None, self_collision=False))
    assert solid_distances(robot, sc.walls, blind.q[::8], blind.t[::8]).min() < 0.0
