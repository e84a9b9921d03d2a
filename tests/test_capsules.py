"""The robot's bodies as capsules (avoidance.collision.capsules, capsule_pairs, capsule_kernels).

Oracles: coal's own distance between a ``coal.Capsule`` placed at each capsule and the
obstacle's coal twin (or the other capsule), recomputed from scratch; central differences in
time of the kernels' distance along random joint motions (the obstacles moving too); the
points a capsule must hold; coal on the URDF's own geometry for the cells' runs.
"""

from __future__ import annotations

from dataclasses import replace

import coal
import numpy as np
import pinocchio as pin
import pytest
from coal_oracle import solid_distances
from obstacle_kinds import SOLID_KINDS, obstacle_below

import controllers
import robots
from avoidance import Box, InvalidParameter, Wall
from avoidance.collision import COAL_TOLERANCE, CapsulePairs, LinkCapsule, coal_twin, fit_capsule
from avoidance.collision import capsule_kernels as ck
from avoidance.collision.capsule_pairs import _z_along
from avoidance.collision.twins import shape_points
from controllers import SingleStepAvoidance, scenarios

OBSTACLE_KINDS = ("wall", "sphere", "box", "capsule", "cylinder", "mesh")


def _to_segment(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Each point's distance to the segment ``a b`` (m)."""
    u = b - a
    s = np.clip((points - a) @ u / max(u @ u, 1e-300), 0.0, 1.0)
    return np.linalg.norm(points - (a + s[:, None] * u), axis=1)


def _principal_capsule_volume(points: np.ndarray) -> float:
    """The least capsule about the points' first principal axis through their mean (m^3)."""
    c = points.mean(axis=0)
    u = np.linalg.svd(points - c)[2][0]
    s = (points - c) @ u
    across = np.linalg.norm(points - c - s[:, None] * u, axis=1)
    r = across.max()
    room = np.sqrt(np.maximum(r * r - across**2, 0.0))
    length = max(np.max(s - room) - np.min(s + room), 0.0)
    return float(np.pi * r * r * length + 4.0 / 3.0 * np.pi * r**3)


@pytest.fixture(scope="module")
def panda():
    return robots.load("panda")


def test_a_fitted_capsule_holds_its_points_and_finds_a_capsule_it_was_sampled_from():
    rng = np.random.default_rng(7)
    a, b, r = np.array([0.1, -0.2, 0.3]), np.array([0.3, 0.1, 0.25]), 0.05
    u = rng.normal(size=(400, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    s = rng.uniform(0.0, 1.0, size=400)
    cloud = a + s[:, None] * (b - a) + r * u  # on the capsule's skin (and its ends' caps)
    cloud = np.vstack([cloud, a + r * u[:50], b + r * u[50:100]])
    fa, fb, fr = fit_capsule(cloud)
    assert np.all(_to_segment(cloud, fa, fb) <= fr + 1e-12)
    assert fr == pytest.approx(r, abs=2e-3)
    ends = sorted([fa, fb], key=lambda e: np.linalg.norm(e - a))
    assert np.linalg.norm(ends[0] - a) < 5e-3 and np.linalg.norm(ends[1] - b) < 5e-3


def test_every_body_capsule_holds_its_urdf_geometry(panda):
    pairs = CapsulePairs(panda, [])
    objects = {g.name: g for g in panda.collision_model.geometryObjects}
    held = [name for c in pairs.capsules for name in c.geometries]
    assert sorted(held) == sorted(objects)  # every geometry, once
    for c in pairs.capsules:
        for name in c.geometries:
            g = objects[name]
            assert g.parentJoint == c.joint
            local = shape_points(g.geometry) @ np.asarray(g.placement.rotation).T
            local = local + np.asarray(g.placement.translation)
            assert np.all(_to_segment(local, c.a, c.b) <= c.radius + 1e-12), name
    # and the search does no worse than the capsule about the points' principal axis
    by_body: dict[str, list] = {}
    for g in panda.collision_model.geometryObjects:
        local = shape_points(g.geometry) @ np.asarray(g.placement.rotation).T
        by_body.setdefault(g.name, []).append(local + np.asarray(g.placement.translation))
    for c in pairs.capsules:
        cloud = np.vstack([p for name in c.geometries for p in by_body[name]])
        assert c.volume <= _principal_capsule_volume(cloud) + 1e-12, c.name


def _coal_capsule(pairs: CapsulePairs, i: int):
    a, b = pairs.ends[i]
    c = pairs.capsules[i]
    shape = coal.Capsule(c.radius, max(c.length, 1e-9))
    return shape, coal.Transform3s(_z_along(b - a), 0.5 * (a + b))


def _configuration(rng) -> np.ndarray:
    return np.array([0.1, -0.4, 0.2, -2.0, 0.1, 1.6, 0.5]) + rng.normal(scale=0.5, size=7)


@pytest.mark.parametrize("kind", OBSTACLE_KINDS)
def test_the_distances_are_coals_between_the_same_capsules(panda, kind):
    rng = np.random.default_rng(11)
    request = coal.DistanceRequest()
    request.gjk_tolerance = request.epa_tolerance = COAL_TOLERANCE
    compared = 0
    for _ in range(8):
        q = _configuration(rng)
        data = panda.model.createData()
        pin.forwardKinematics(panda.model, data, q)
        ob = obstacle_below(kind, data.oMi[6].translation)
        pairs = CapsulePairs(panda, [ob], self_collision=(kind == "wall"), reach=100.0)
        terms = pairs.terms(q, np.zeros(7))
        for p, (i, j, own) in enumerate(pairs.pairs):
            s1, T1 = _coal_capsule(pairs, i)
            s2, T2 = _coal_capsule(pairs, j) if own else (coal_twin(ob)[0], coal_twin(ob)[1](0.0))
            result = coal.DistanceResult()
            expected = coal.distance(s1, T1, s2, T2, request, result)
            if expected > 1e-4:  # apart (inside, the axis depth is not coal's EPA depth)
                assert terms.d[p] == pytest.approx(expected, abs=1e-6), pairs.labels()[p]
                gap = terms.points[p, 1] - terms.points[p, 0]  # the witnesses on the skins
                assert np.linalg.norm(gap) == pytest.approx(expected, abs=1e-6)
                compared += 1
            else:
                assert terms.d[p] < 2e-4
    assert compared >= 20


MOTIONS = [(kind, moving) for kind in OBSTACLE_KINDS for moving in (False, True)] + [
    (kind, "turning") for kind in SOLID_KINDS
]


@pytest.mark.parametrize(("kind", "moving"), MOTIONS, ids=[f"{k}-{m}" for k, m in MOTIONS])
def test_the_rows_and_rates_are_the_distances_derivatives(panda, kind, moving):
    t0, h = 0.4, 1e-5
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(3):
        q0, v, acc = _configuration(rng), rng.normal(scale=0.8, size=7), rng.normal(size=7)
        data = panda.model.createData()
        pin.forwardKinematics(panda.model, data, q0)
        ob = obstacle_below(kind, data.oMi[6].translation, moving)
        pairs = CapsulePairs(panda, [ob], self_collision=True, reach=100.0)

        def d(t, q0=q0, v=v, acc=acc, pairs=pairs):
            s = t - t0
            q = pin.integrate(panda.model, q0, v * s + 0.5 * acc * s * s)
            return pairs.terms(q, np.zeros(7), t).d.copy()

        terms = pairs.terms(q0, v, t0)
        slope = (d(t0 + h) - d(t0 - h)) / (2 * h)
        for p, (_, _, own) in enumerate(pairs.pairs):
            if terms.d[p] > 1e-3:  # apart: a smooth distance (witnesses need not be unique)
                assert terms.d_dot[p] == pytest.approx(slope[p], abs=2e-5), pairs.labels()[p]
                if own or not moving:  # the row times v is the rate when nothing else moves
                    assert terms.rows[p] @ v == pytest.approx(terms.d_dot[p], abs=1e-12)
                checked += 1
    assert checked >= 10


def test_far_pairs_are_a_lower_bound_and_near_ones_exact(panda):
    rng = np.random.default_rng(2)
    solids = [obstacle_below(k, np.array([0.5, 0.1, 0.42])) for k in ("box", "cylinder", "capsule")]
    far = CapsulePairs(panda, solids, reach=0.0)
    exact = CapsulePairs(panda, solids, reach=100.0)
    seen_far = 0
    for _ in range(10):
        q = _configuration(rng)
        a, b = far.terms(q, np.zeros(7)), exact.terms(q, np.zeros(7))
        assert np.all(b.near)
        assert np.all(a.d <= b.d + 1e-12)
        assert np.array_equal(a.d[a.near], b.d[a.near])
        seen_far += int(np.count_nonzero(~a.near))
    assert seen_far > 0


def test_self_pairs_leave_out_what_cannot_touch():
    ur5 = robots.load("ur5")
    pairs = CapsulePairs(ur5, [], self_collision=True)
    labels = pairs.labels()
    assert "wrist_1_link | wrist_3_link" not in labels  # close always, never touching
    parents = ur5.model.parents
    for i, k in zip(pairs.first, pairs.second, strict=True):
        a, b = int(pairs.joints[i]), int(pairs.joints[k])
        assert a != b and parents[a] != b and parents[b] != a
    home = pairs.terms(pin.neutral(ur5.model), np.zeros(6))
    assert np.all(home.d > 0.0)
    # the capsules of the wrist 1 and 3 links: apart at every joint angle of the wrist 2
    every = CapsulePairs(ur5, [], self_collision=False)
    w1, w3 = every.names.index("wrist_1_link"), every.names.index("wrist_3_link")
    p, q = np.zeros(3), np.zeros(3)
    for angle in np.linspace(-np.pi, np.pi, 73):
        config = pin.neutral(ur5.model)
        config[4] = angle
        every.terms(config, np.zeros(6))
        e = every.ends
        gap = ck._segments(e[w1, 0], e[w1, 1], e[w3, 0], e[w3, 1], p, q)
        assert gap - every.radii[w1] - every.radii[w3] > 0.0


def test_nearly_parallel_rows_go_into_an_earlier_one_that_stays():
    rows = np.array([[1.0, 0.0, 0.0], [0.99, 0.05, 0.0], [0.0, 1.0, 0.0], [0.98, 0.0, 0.1]])
    d = np.array([0.01, 0.01, 0.01, 0.01])
    group = np.array([0, 0, 0, 1])
    source, target, scale = np.zeros(4, np.int64), np.zeros(4, np.int64), np.zeros(4)
    m = ck.parallel_rows(rows, d, 0.15, group, 0.95, source, target, scale, np.zeros(4, bool))
    assert m == 1 and source[0] == 1 and target[0] == 0  # the other group's row stays
    assert scale[0] == pytest.approx(1.0 / np.linalg.norm(rows[1]))
    d[0] = 1.0  # the first row far: the second is kept and nothing merges into the far one
    m = ck.parallel_rows(rows, d, 0.15, group, 0.95, source, target, scale, np.zeros(4, bool))
    assert m == 0


def test_a_controller_takes_capsules_and_refuses_a_bad_geometry(panda):
    table = Box((0.5, 0.0, 0.15), (0.35, 0.45, 0.02), name="table")
    ctl = SingleStepAvoidance(panda, obstacles=[table], points=[], kp=100.0, geometry="capsules")
    assert isinstance(ctl.setup.collision, CapsulePairs)
    q = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
    tau = ctl.torque(q, np.zeros(7), panda.ee_position(q), np.zeros(3), np.zeros(3), t=0.0)
    assert np.all(np.isfinite(tau))
    with pytest.raises(InvalidParameter) as err:
        SingleStepAvoidance(panda, obstacles=[table], points=[], kp=100.0, geometry="capsule")
    assert err.value.name == "geometry" and "capsules" in str(err.value)


@pytest.mark.parametrize("name", ["panda_table", "ur5_person"])
def test_a_cell_run_with_capsules_keeps_the_urdf_geometry_off(name):
    sc = replace(scenarios.get(name), geometry="capsules")
    result = controllers.run(sc)
    robot = robots.load(sc.robot)
    assert np.all(np.isfinite(result.tau))
    closest = solid_distances(robot, sc.walls, result.q[::4], result.t[::4]).min()
    assert closest >= sc.settings.safety_distance - 0.05e-3, f"{closest * 1e3:.3f} mm"
    assert result.metrics["min_geometry_clearance"] >= sc.settings.safety_distance - 0.05e-3
    assert result.metrics["ticks_relaxed"] == 0 and result.metrics["ticks_brake"] == 0
    if sc.orientation is not None:
        assert np.degrees(result.metrics["max_orientation_error"]) < 1.0


def test_a_scenario_file_keeps_capsules(tmp_path):
    sc = replace(scenarios.get("panda_table"), geometry="capsules")
    path = tmp_path / "cell.toml"
    controllers.write_scenario(sc, path)
    assert controllers.read_scenario(path).geometry == "capsules"


def test_against_a_wall_the_second_rate_is_exact(panda):
    """A capsule's distance to a plane is its nearer end's: d_ddot = row . a + d_ddot0 exactly."""
    t0, h = 0.0, 1e-4
    rng = np.random.default_rng(9)
    wall = Wall((0.0, 0.3, 1.0), 0.05)
    pairs = CapsulePairs(panda, [wall], reach=100.0)
    for _ in range(4):
        q0, v, acc = _configuration(rng), rng.normal(scale=2.0, size=7), rng.normal(size=7)

        def d(t, q0=q0, v=v, acc=acc):
            q = pin.integrate(panda.model, q0, v * t + 0.5 * acc * t * t)
            vt = v + acc * t  # the joint velocity along the motion (its tangent)
            return pairs.terms(q, vt, t).d.copy()

        terms = pairs.terms(q0, v, t0)
        second = (d(h) - 2 * d(0.0) + d(-h)) / (h * h)
        expected = terms.rows @ acc + terms.d_ddot0
        assert np.allclose(expected, second, atol=2e-3), np.abs(expected - second).max()


def test_capsules_of_ones_own_are_taken_as_given(panda):
    """A capsule on link 4 given by hand: its distance to a wall is its nearer end's."""
    mine = LinkCapsule(
        "my forearm", 4, np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.2]), 0.04, ()
    )
    wall = Wall((0.0, 0.0, 1.0), 0.1)
    pairs = CapsulePairs(panda, [wall], capsules=[mine])
    q = np.array([0.2, -0.5, 0.1, -2.0, 0.3, 1.5, 0.0])
    data = panda.model.createData()
    pin.forwardKinematics(panda.model, data, q)
    M = data.oMi[4]
    ends = [M.act(mine.a), M.act(mine.b)]
    expected = min(e[2] for e in ends) - 0.1 - 0.04
    assert pairs.labels() == ["my forearm | wall"]
    assert pairs.terms(q, np.zeros(7)).d[0] == pytest.approx(expected, abs=1e-12)


def test_self_pairs_of_an_arm_with_continuous_joints():
    """Three continuous joints (nq = 6, nv = 3): the first link and the third can fold together."""
    import types

    model = pin.Model()
    gm = pin.GeometryModel()
    parent = 0
    for k in range(3):
        placement = pin.SE3(np.eye(3), np.array([0.3 if k else 0.0, 0.0, 0.0]))
        parent = model.addJoint(parent, pin.JointModelRUBZ(), placement, f"j{k}")
        model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
        model.addFrame(pin.Frame(f"link{k}", parent, 0, pin.SE3.Identity(), pin.FrameType.BODY))
        along = pin.SE3(pin.utils.rpyToMatrix(0.0, np.pi / 2, 0.0), np.array([0.15, 0.0, 0.0]))
        gm.addGeometryObject(pin.GeometryObject(f"g{k}", parent, along, coal.Capsule(0.03, 0.2)))
    arm = types.SimpleNamespace(model=model, collision_model=gm, name="folding")
    pairs = CapsulePairs(arm, [], self_collision=True)
    assert model.nq == 6 and pairs.labels() == ["g0 | g2"]  # the neighbours left out
    folded = np.array([1.0, 0.0, -1.0, 0.0, -1.0, 0.0])  # cos, sin of 0, pi, pi
    assert pairs.terms(folded, np.zeros(3)).d[0] < 0.0
