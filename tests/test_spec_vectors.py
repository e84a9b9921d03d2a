"""Every vector of shared/spec/vectors.json (copied to tests/data/) reproduced twice:
by the closed forms of robots.analytic and by the Pinocchio models of robots.load.

The vectors give the CRS arm in the thesis's frame 0 (at the shoulder); the world frame of
armguard's model is the floor frame, l1 = 0.254 m lower.
"""

from __future__ import annotations

import numpy as np
import pytest

from robots.analytic import crs_3dof, planar_2link

TOL = 1e-9  # the vectors carry 12 decimals
SHOULDER = np.array([0.0, 0.0, 0.254])


def _world_transform(T0):
    T = np.array(T0, dtype=float)
    T[:3, 3] += SHOULDER
    return T


def test_planar_fk(vectors, planar):
    for case in vectors["planar"]["fk"]:
        q = case["q"]
        for p in (planar_2link.fk(q), planar.ee_position(q)):
            np.testing.assert_allclose(p[:2], case["p"], atol=TOL)
        np.testing.assert_allclose(planar_2link.transform(q), case["T03"], atol=TOL)
        np.testing.assert_allclose(
            planar.frame_placement(q, "tool").homogeneous, case["T03"], atol=TOL
        )
        np.testing.assert_allclose(planar_2link.elbow(q)[:2], case["elbow"], atol=TOL)


def test_crs_fk(vectors, crs):
    inch = vectors["articulated"]["params"]["inch"]
    for case in vectors["articulated"]["fk"]:
        q = case["q"]
        for p in (crs_3dof.fk(q), crs.ee_position(q)):
            np.testing.assert_allclose(p - SHOULDER, case["p_m"], atol=TOL)
            np.testing.assert_allclose(p / inch, case["p_fig_in"], atol=TOL / inch)
        np.testing.assert_allclose(crs_3dof.transform(q), _world_transform(case["T04"]), atol=TOL)
        np.testing.assert_allclose(
            crs.frame_placement(q, "tool").homogeneous, _world_transform(case["T04"]), atol=TOL
        )
        np.testing.assert_allclose(crs_3dof.elbow(q) - SHOULDER, case["elbow_m"], atol=TOL)


@pytest.mark.parametrize("arm", ["planar", "articulated"])
def test_jacobians(vectors, planar, crs, arm):
    oracle, robot, rows = (planar_2link, planar, 2) if arm == "planar" else (crs_3dof, crs, 3)
    for case in vectors[arm]["jacobian"]:
        q = case["q"]
        for J in (oracle.jacobian(q), robot.ee_jacobian(q)):
            np.testing.assert_allclose(J[:rows], case["J0"], atol=TOL)
        for J in (oracle.tool_jacobian(q), robot.frame_jacobian(q, "tool", "local")[:3]):
            np.testing.assert_allclose(J[:rows], case["J_tool"], atol=TOL)


def test_planar_ik(vectors, planar):
    for case in vectors["planar"]["ik"]:
        if case["branch_plus"] is None:
            continue  # unreachable: tested in test_unreachable_vectors
        sols = planar_2link.ik(case["p"])
        np.testing.assert_allclose(sols["plus"], case["branch_plus"], atol=TOL)
        np.testing.assert_allclose(sols["minus"], case["branch_minus"], atol=TOL)
        for q in sols.values():
            np.testing.assert_allclose(planar.ee_position(q)[:2], case["p"], atol=TOL)


def test_crs_ik(vectors, crs):
    names = {
        "elbow_up": "front_plus",
        "elbow_down": "front_minus",
        "back_b+": "back_plus",
        "back_b-": "back_minus",
    }
    checked = 0
    for case in vectors["articulated"]["ik"]:
        if "elbow_up" not in case:
            continue
        target = np.asarray(case["p_m"]) + SHOULDER
        sols = crs_3dof.ik(target)
        for key, branch in names.items():
            np.testing.assert_allclose(sols[branch], case[key], atol=TOL)
            np.testing.assert_allclose(crs.ee_position(sols[branch]), target, atol=TOL)
            checked += 1
    assert checked >= 4 * 6


def test_unreachable_vectors(vectors):
    from robots.errors import UnreachableError

    planar_out = [c for c in vectors["planar"]["ik"] if c["branch_plus"] is None]
    crs_out = [c for c in vectors["articulated"]["ik"] if "elbow_up" not in c]
    assert planar_out and crs_out
    for case in planar_out:
        with pytest.raises(UnreachableError):
            planar_2link.ik(case["p"])
    for case in crs_out:
        with pytest.raises(UnreachableError):
            crs_3dof.ik(np.asarray(case["p_fig_in"]) * 0.0254)


@pytest.mark.parametrize("arm", ["planar", "articulated"])
def test_dynamics(vectors, planar, crs, arm):
    oracle, robot = (planar_2link, planar) if arm == "planar" else (crs_3dof, crs)
    for case in vectors[arm]["dynamics"]:
        q, v, a = case["q"], case["qd"], case["qdd"]
        for tau in (oracle.inverse_dynamics(q, v, a), robot.inverse_dynamics(q, v, a)):
            np.testing.assert_allclose(tau, case["tau"], atol=TOL)
        for M in (oracle.mass_matrix(q), robot.mass_matrix(q)):
            np.testing.assert_allclose(M, case["M"], atol=TOL)
        for G in (oracle.gravity(q), robot.gravity(q)):
            np.testing.assert_allclose(G, case["G"], atol=TOL)
        cv = robot.nonlinear_effects(q, v) - robot.gravity(q)
        for c in (oracle.coriolis(q, v), cv):
            np.testing.assert_allclose(c, case["Cqd"], atol=TOL)


def test_forces(vectors):
    for case in vectors["planar"]["force"]:
        q = case["q"]
        tau_tool = planar_2link.force_to_torque(q, case["F_tool_frame"], frame="tool")
        np.testing.assert_allclose(tau_tool, case["tau"], atol=TOL)
        tau_world = planar_2link.force_to_torque(q, case["F_base_frame"])
        np.testing.assert_allclose(tau_world, case["tau_check_J0T_F0"], atol=TOL)
    for case in vectors["articulated"]["force"]:
        q = case["q"]
        tau = crs_3dof.force_to_torque(q, case["F_tool_frame"], frame="tool")
        np.testing.assert_allclose(tau, case["tau"], atol=TOL)
        # The same force in world axes, through the world Jacobian.
        f_world = crs_3dof.transform(q)[:3, :3] @ case["F_tool_frame"]
        np.testing.assert_allclose(crs_3dof.force_to_torque(q, f_world), case["tau"], atol=TOL)


def test_scenario_path_starts(vectors):
    for sc in vectors["scenarios"]:
        if "q_path_start_plus" in sc:
            q = planar_2link.ik_branch(sc["path_start"][:2], "plus")
            np.testing.assert_allclose(q, sc["q_path_start_plus"], atol=TOL)


# --------------------------------------------------------------------------- thesis typos
def _planar_tau_as_printed(q, v, a, length=1.0, m1=1.0, m2=1.0, g=9.81):
    """tau of the thesis as printed (OCR L117-122, SPEC 4.2): tau1's last gravity term reads
    m2 g l cos(q1 + q2) where the physics needs m2 g l cos(q1)."""
    l = length  # noqa: E741 (the thesis's symbol)
    q1, q2 = q
    v1, v2 = v
    a1, a2 = a
    c2, s2 = np.cos(q2), np.sin(q2)
    c1, c12 = np.cos(q1), np.cos(q1 + q2)
    tau1 = (
        (m1 / 3 + 4 * m2 / 3 + m2 * c2) * l**2 * a1
        + (m2 / 3 + m2 * c2 / 2) * l**2 * a2
        - m2 * s2 * l**2 * v1 * v2
        - 0.5 * m2 * s2 * l**2 * v2**2
        + 0.5 * m1 * g * l * c1
        + 0.5 * m2 * g * l * c12
        + m2 * g * l * c12
    )
    tau2 = (
        (m2 / 3 + m2 * c2 / 2) * l**2 * a1
        + m2 * l**2 / 3 * a2
        + 0.5 * m2 * s2 * l**2 * v1**2
        + 0.5 * m2 * g * l * c12
    )
    return np.array([tau1, tau2])


def test_thesis_planar_torque_typo_is_documented(vectors, planar):
    """The printed tau1 is the vectors' 'as printed' value; physics (Pinocchio) differs by exactly
    m2 g l (cos(q1 + q2) - cos q1), and the closed forms follow the physics."""
    worst = 0.0
    for case in vectors["planar"]["dynamics"]:
        q, v, a = case["q"], case["qd"], case["qdd"]
        printed = _planar_tau_as_printed(q, v, a)
        np.testing.assert_allclose(printed, case["tau_as_printed_in_thesis"], atol=TOL)
        physics = planar.inverse_dynamics(q, v, a)
        typo = 9.81 * (np.cos(q[0] + q[1]) - np.cos(q[0]))
        np.testing.assert_allclose(printed - physics, [typo, 0.0], atol=TOL)
        worst = max(worst, abs(typo))
    assert worst > 1.0  # the vectors include states where the typo matters


def test_thesis_articulated_torques_are_wrong_and_not_used(vectors, crs):
    """The CRS torque lines printed in the thesis are the planar ones copied over (SPEC 4.3):
    at rest at q = 0 they claim 4.98 N m on the vertical waist axis, where physics gives 0."""
    rest = vectors["articulated"]["dynamics"][0]
    assert rest["q"] == [0.0, 0.0, 0.0] and rest["qd"] == [0.0, 0.0, 0.0]
    assert rest["tau_as_printed_in_thesis_WRONG"][0] == pytest.approx(4.98348, abs=1e-5)
    assert crs.inverse_dynamics(rest["q"], rest["qd"], rest["qdd"])[0] == pytest.approx(0.0)
    assert crs_3dof.gravity(rest["q"])[0] == 0.0
