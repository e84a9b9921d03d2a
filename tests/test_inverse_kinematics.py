"""Analytic IK: every branch round-trips through FK; boundaries and singular points give no NaN."""

from __future__ import annotations

import numpy as np
import pytest
from fast import examples
from hypothesis import given, settings
from hypothesis import strategies as st

import robots
from robots.analytic import crs_3dof, planar_2link, wrap_angle
from robots.errors import ArmguardError, InvalidParameter, SingularTargetError, UnreachableError

PROPERTY = settings(max_examples=examples(200), derandomize=True, deadline=None)
angles = st.floats(-np.pi, np.pi, allow_nan=False)


@PROPERTY
@given(q1=angles, q2=angles)
def test_planar_fk_then_ik_recovers_q_on_one_branch(q1, q2):
    q = np.array([q1, q2])
    p = planar_2link.fk(q)
    if np.hypot(p[0], p[1]) < 1e-6:  # the base point: singular, tested below
        return
    solutions = planar_2link.ik(p)
    assert set(solutions) == {"plus", "minus"}
    for sol in solutions.values():
        assert np.all(np.isfinite(sol))
        np.testing.assert_allclose(planar_2link.fk(sol), p, atol=1e-9)
    branch = "plus" if wrap_angle(q2) >= 0 else "minus"
    err = wrap_angle(solutions[branch] - q)
    np.testing.assert_allclose(err, 0.0, atol=1e-6)


@PROPERTY
@given(q1=angles, q2=angles, q3=st.floats(-3.0, 3.0))
def test_crs_fk_then_ik_recovers_q_on_one_of_four_branches(q1, q2, q3):
    q = np.array([q1, q2, q3])
    p = crs_3dof.fk(q)
    if np.hypot(p[0], p[1]) < 1e-6:  # on the waist axis: singular, tested below
        return
    solutions = crs_3dof.ik(p)
    assert set(solutions) == set(crs_3dof.branches)
    for sol in solutions.values():
        assert np.all(np.isfinite(sol))
        np.testing.assert_allclose(crs_3dof.fk(sol), p, atol=1e-9)
    best = min(np.max(np.abs(wrap_angle(sol - q))) for sol in solutions.values())
    assert best < 1e-6


def test_branch_conventions(vectors):
    # Planar "plus" has q2 >= 0; for a target on +x its elbow is below the x axis.
    q = planar_2link.ik([0.75, 0.0])["plus"]
    assert q[1] > 0 and planar_2link.elbow(q)[1] < 0
    np.testing.assert_allclose(q[0], -q[1] / 2)  # equal links on the x axis
    # CRS "front_plus" is elbow-up for a forward reach (SPEC 3.2): elbow above the shoulder.
    p = np.array([9.5, 0.0, 5.0]) * 0.0254
    up, down = crs_3dof.ik_branch(p, "elbow_up"), crs_3dof.ik_branch(p, "elbow_down")
    assert up[2] > 0 > down[2]
    assert crs_3dof.elbow(up)[2] > crs_3dof.base_height > crs_3dof.elbow(down)[2]
    np.testing.assert_array_equal(up, crs_3dof.ik(p)["front_plus"])


@pytest.mark.parametrize(
    ("oracle", "q_edge"),
    [(planar_2link, [0.4, 0.0]), (crs_3dof, [0.3, -0.2, 0.0])],
)
def test_outer_reach_limit_gives_the_unique_stretched_solution(oracle, q_edge):
    p = oracle.fk(q_edge)
    sols = list(oracle.ik(p).values())
    for sol in sols:
        assert np.all(np.isfinite(sol))
        np.testing.assert_allclose(oracle.fk(sol), p, atol=1e-9)
    np.testing.assert_allclose(sols[0], q_edge, atol=1e-7)
    np.testing.assert_allclose(sols[0], sols[1], atol=1e-7)  # plus and minus coincide


def test_rounding_past_the_reach_limit_is_tolerated_not_nan():
    p = planar_2link.fk([0.0, 0.0]) * (1 + 1e-12)
    for sol in planar_2link.ik(p).values():
        np.testing.assert_allclose(sol, [0.0, 0.0], atol=1e-5)


@pytest.mark.parametrize(
    ("oracle", "target", "excess"),
    [
        (planar_2link, [2.1, 0.0], 0.1),
        (planar_2link, [0.0, -3.0, 0.0], 1.0),
        (crs_3dof, np.array([21.0, 0.0, 10.0]) * 0.0254, 0.0254),
        (crs_3dof, [0.0, 0.4, 0.254 + 0.4], np.sqrt(0.32) - 0.508),
    ],
)
def test_unreachable_targets_say_by_how_much(oracle, target, excess):
    with pytest.raises(UnreachableError) as info:
        oracle.ik(target)
    err = info.value
    assert isinstance(err, ArmguardError)
    assert err.excess == pytest.approx(excess, abs=1e-12)
    assert "unreachable by" in str(err) and f"{err.reach[1]:.6g}" in str(err)


def test_planar_target_out_of_the_plane_is_unreachable():
    with pytest.raises(UnreachableError, match="plane"):
        planar_2link.ik([1.0, 0.0, 0.2])


@pytest.mark.parametrize(
    ("oracle", "target", "match"),
    [
        (planar_2link, [0.0, 0.0], "base point"),
        (crs_3dof, [0.0, 0.0, 0.254 + 0.3], "waist axis"),
        (crs_3dof, [0.0, 0.0, 0.254 - 0.1], "waist axis"),
        (crs_3dof, [0.0, 0.0, 0.254], "shoulder"),
    ],
)
def test_singular_targets_raise_a_clear_error(oracle, target, match):
    with pytest.raises(SingularTargetError, match=match):
        oracle.ik(target)


def test_unequal_links_reach_the_inner_boundary():
    arm = robots.analytic.PlanarTwoLink(l1=1.0, l2=0.6)
    p = arm.fk([0.2, np.pi])  # |p| = 0.4, the inner boundary
    for sol in arm.ik(p).values():
        np.testing.assert_allclose(arm.fk(sol), p, atol=1e-9)
    with pytest.raises(UnreachableError) as info:
        arm.ik([0.3, 0.0])
    assert info.value.excess == pytest.approx(0.1)


def test_bad_branch_and_bad_targets_are_invalid_parameters():
    with pytest.raises(InvalidParameter, match="branch"):
        crs_3dof.ik_branch([0.3, 0.0, 0.2], "sideways")
    with pytest.raises(InvalidParameter, match="branch"):
        planar_2link.ik_branch([0.5, 0.0], "elbow_up")
    for bad in ([np.nan, 0.0], [0.5], "0.5,0", [[0.5, 0.0]], None):
        with pytest.raises(InvalidParameter, match="p="):
            planar_2link.ik(bad)
