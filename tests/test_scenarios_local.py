"""The thesis's local scenarios end to end: armguard's local QP against the thesis-style law.

The targets of the local-avoidance issue, measured on the Pinocchio plant (RK4, 1 ms): on every
thesis scenario the QP keeps every checked point out of the wall (penetration <= 0.05 mm) and
deviates from the wall-clipped path no more than the thesis-style law at its 10 ms update step
on the same scenario, run side by side here.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

import robots
from controllers import LocalSettings, run
from controllers.experiments.metrics import point_clearances
from controllers.scenarios import get

PENETRATION = 0.05e-3  # m
INCH = 0.0254  # m
#: SPEC 6.3's runs of the thesis-style law at 10 ms, by scenario (``vectors.json``)
SPEC_RUNS = {
    "fig4_7": "Fig4.7 P-circle local",
    "fig4_8": "Fig4.8 P-diamond local",
    "fig4_12": "Fig4.12 A-circle local",
}
#: The issue's rounded figures of that law (deviation, penetration; m): upper bounds the
#: look-ahead QP must beat
THESIS_10MS = {
    "fig4_7": (28.7e-3, 14.7e-3),
    "fig4_8": (3.1e-3, 1.3e-3),
    "fig4_12": (5.6e-3, 2.5e-3),
}


def _spec(vectors: dict, name: str) -> tuple[float, float]:
    """SPEC's (max deviation, max penetration) of the law at 10 ms on ``name`` (m)."""
    r = vectors["closed_loop_reference_runs"][SPEC_RUNS[name]]
    if "wall_min_x_in" in r:  # the CRS arm: the thesis draws inches, the wall at x = 5 in
        return r["max_err_after_hold_in"] * INCH, (5.0 - r["wall_min_x_in"]) * INCH
    return r["max_err_after_hold"], 0.3 - r["wall_min_x"]


@functools.cache
def _run(name: str, method: str, **kwargs):
    return run(name, method, **kwargs)


@pytest.mark.parametrize("step", ["0.001", "0.002", "0.005", "0.01", "0.02"])
def test_thesis_law_reproduces_the_step_size_sweep_of_spec_8(vectors, step):
    """SPEC 8: planar circle, Kp 95: (max error, penetration) at every update step, to 1e-4."""
    spec = vectors["closed_loop_reference_runs"]["local_step_sweep_planar_circle"][step]
    m = _run("fig4_7", "thesis-local", update_step=float(step)).metrics
    assert m["max_deviation"] == pytest.approx(spec["max_err_m"], rel=1e-4)
    assert m["max_penetration"] == pytest.approx(spec["max_penetration_m"], rel=1e-4)


@pytest.mark.parametrize("name", list(THESIS_10MS))
def test_thesis_law_at_10ms_matches_spec(vectors, name):
    m = _run(name, "thesis-local").metrics
    dev, pen = _spec(vectors, name)
    assert m["max_deviation"] == pytest.approx(dev, rel=1e-4)
    assert m["max_penetration"] == pytest.approx(pen, rel=1e-4)


@pytest.mark.parametrize("name", list(THESIS_10MS))
def test_local_qp_beats_the_thesis_law_on_both_axes(name):
    local = _run(name, "local").metrics
    thesis = _run(name, "thesis-local").metrics
    assert local["max_penetration"] <= PENETRATION
    assert local["max_deviation"] <= thesis["max_deviation"]
    assert local["max_deviation"] <= THESIS_10MS[name][0]
    assert local["solver_failures"] <= 5
    assert local["ticks_brake"] == 0


def test_local_qp_on_the_circle_against_the_thesis_law_at_fine_steps():
    """Fig 4.7: the law at 1 ms (3.0 mm / 2.4 mm) needs 2.6 kN m; the QP holds the wall within
    150/40 N m, tracks with a smaller RMS error than the law at 1 ms, and deviates less than
    the law at 5 ms (its maximum deviation is the velocity step where the loop starts)."""
    local = _run("fig4_7", "local")
    law1 = _run("fig4_7", "thesis-local", update_step=0.001).metrics
    law5 = _run("fig4_7", "thesis-local", update_step=0.005).metrics
    m = local.metrics
    assert m["max_penetration"] <= PENETRATION < law1["max_penetration"]
    assert m["rms_tracking_error"] < law1["rms_tracking_error"]
    assert m["max_deviation"] < law5["max_deviation"]
    limit = np.array(local.metadata["torque_limit"])
    assert np.all(np.abs(local.tau) <= limit + 1e-9)
    assert law1["peak_torque_path"] > 10 * m["peak_torque_path"]


@pytest.mark.parametrize("name", ["fig4_7", "fig4_8", "fig4_12", "crs_redundant", "panda_wall"])
def test_every_local_scenario_starts_cleanly(name):
    """From q = 0 (stretched, singular for the thesis arms): the joint-space approach."""
    r = _run(name, "local")
    assert np.all(np.isfinite(r.tau))
    assert np.all(r.diagnostics["status"][:300] == 0)
    sc = get(name)
    robot = robots.load(sc.robot)
    clear = point_clearances(robot, r.q, sc.walls, sc.points, r.t)
    assert clear.min() >= -PENETRATION
    # at the path start the tool is on the reference (along the task's axes), within the
    # anticipation of the reference's velocity step there (the horizon sees it coming)
    k = round(sc.hold / sc.dt)
    axes = list(sc.task_axes or (0, 1, 2))
    assert np.linalg.norm((r.ee[k] - sc.path.start)[axes]) < 1e-2


# (scenario, method, point, the clearance gained (mm), the clearance kept with it (mm)): the
# two-rate form's, its plans made from predicted states 10 ms apart, depends on the plans'
# fine print (Panda 71.5 mm without the term; the CRS 0.4 mm unpolished, 49.8 polished), so
# its gain is bounded loosely and its floor is the figure that counts. The superseded horizon
# form (its QP is the two-rate form's planner) ran the CRS elbow to the wall without the term
# (0.0 mm); its case, 33 s of the suite, was dropped with the safety gate's tests.
_GRADIENT_PROJECTION = [
    ("crs_redundant", "local", 1, 2.0, 50.0),
    ("panda_wall", "local", 1, 5.0, 75.0),
]


@pytest.mark.parametrize(("name", "method", "point", "gain_mm", "floor_mm"), _GRADIENT_PROJECTION)
def test_gradient_projection_gains_clearance_at_unchanged_task_error(
    name, method, point, gain_mm, floor_mm
):
    sc = get(name)
    robot = robots.load(sc.robot)
    base = sc.settings or LocalSettings()
    results = {}
    for label, weight in (("off", 0.0), ("on", base.nullspace_weight)):
        st = LocalSettings(**{**base.__dict__, "nullspace_weight": weight})
        r = run(sc, method, settings=st)
        in_loop = r.t >= sc.hold
        clear = point_clearances(robot, r.q[in_loop], sc.walls, sc.points)[:, point, 0]
        results[label] = (clear.min(), r.metrics["rms_tracking_error"], r.metrics)
    gained = results["on"][0] - results["off"][0]
    assert gained * 1e3 >= gain_mm
    assert results["on"][0] * 1e3 >= floor_mm
    assert abs(results["on"][1] - results["off"][1]) < 0.05e-3  # task RMS unchanged (m)
    for label in ("on", "off"):
        assert results[label][2]["max_penetration"] <= PENETRATION


def test_moving_wall_off_line_cannot_react_on_line_can():
    """The thesis's conclusion as a number: the global plan, made for the wall at t = 0, runs
    into the advancing wall; the local QP, with the wall's motion in its rows, does not."""
    local = _run("moving_wall", "local").metrics
    assert local["max_penetration"] <= PENETRATION
    for method in ("global-optimize", "global-clip"):
        assert _run("moving_wall", method).metrics["max_penetration"] > 5e-3
    assert local["ticks_brake"] == 0


def test_sphere_on_the_path_keeps_the_whole_arm_clear():
    r = _run("sphere_obstacle", "local")
    sc = get("sphere_obstacle")
    clear = point_clearances(robots.load(sc.robot), r.q, sc.walls, sc.points, r.t)
    assert clear.min() >= -PENETRATION
    assert r.metrics["max_penetration"] <= PENETRATION
    with pytest.raises(robots.InvalidParameter, match="method"):
        run("sphere_obstacle", "global-clip")  # global-clip takes walls only


#: The look-ahead form's tracking, kept by the two-rate LocalAvoidance (the real-time issue's
#: targets, the look-ahead QP solved every tick's figures): max deviation from the clipped path (m)
TWO_RATE_DEVIATION = {
    "fig4_7": 7.0e-3,
    "fig4_8": 0.5e-3,
    "fig4_12": 1.6e-3,
    "panda_wall": 1.0e-3,
    "crs_redundant": 0.3e-3,
}


@pytest.mark.parametrize("name", [*TWO_RATE_DEVIATION, "moving_wall", "sphere_obstacle"])
def test_the_two_rate_form_keeps_the_look_ahead_tracking(name):
    r = _run(name, "local")
    m = r.metrics
    assert m["max_penetration"] <= PENETRATION
    if name in TWO_RATE_DEVIATION:
        assert m["max_deviation"] <= TWO_RATE_DEVIATION[name]
    assert m["ticks_relaxed"] == m["ticks_brake"] == 0
    age = r.diagnostics["plan_age"]
    s = LocalSettings()
    assert np.all(np.isinf(age[: s.plan_latency]))  # no plan before the first is due
    young = age[s.plan_latency :]
    assert np.all(young <= (s.plan_latency + s.replan_ticks - 1) * r.metadata["dt"] + 1e-9)
