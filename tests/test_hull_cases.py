"""The gate on the URDF's convex hulls: cases where the rows alone take a hull into a wall.

A small random search of ``panda_table`` (its table, the box on it, self-collision, the
gripper held down) with ``armguard falsify``'s cases (a fast start, an adversarial wall 0.5-0.6
mm past where the plain brake brings any collision geometry closest) found the single-step
rows alone, without the gate, taking the hulls 3.3 and 12.2 mm into the wall (as written to
the files; 4.2 and 12.4 in the search, whose parameters the files round). Oracle: coal's
distance of every URDF collision geometry (each mesh's own hull) to every obstacle, at every
tick (``controllers/experiments/falsify_geometry.py``).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import controllers
import robots
from avoidance import Box
from avoidance.collision import CollisionPairs
from controllers.experiments.falsify_geometry import geometry_clearance
from controllers.experiments.scenario_files import read_scenario
from controllers.online.single_step.gate import Gatekeeper

DATA = Path(__file__).parent / "data"
PENETRATION = 0.05e-3  # m
CASES = ["panda_table_hull_case_1", "panda_table_hull_case_2"]


def _case(name: str):
    return read_scenario(DATA / f"{name}.toml")


def _clearance(case, method: str) -> float:
    run = controllers.run(case, method=method)
    return geometry_clearance(case.load_robot(), case, run.q, run.t)


@pytest.mark.parametrize("name", CASES)
def test_the_plain_brake_keeps_the_hulls_clear(name):
    assert _clearance(_case(name), "plain-brake") > 0.4e-3


@pytest.mark.parametrize("name", CASES)
def test_the_rows_alone_take_a_hull_into_the_wall(name):
    case = _case(name)
    off = dataclasses.replace(case.settings, verified_stop=False)
    assert _clearance(dataclasses.replace(case, settings=off), "single-step") < -3e-3


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("form", ["single-step", "local"])
def test_the_gate_keeps_the_hulls_out(name, form):
    assert _clearance(_case(name), form) >= -PENETRATION


def test_the_gate_is_on_for_hulls_and_self_pairs_and_off_for_capsule_self_pairs():
    robot = robots.load("panda")
    table = Box((0.5, 0.0, 0.15), (0.35, 0.45, 0.02))
    hulls = controllers.SingleStepAvoidance(
        robot, obstacles=[table], points=[], geometry="collision", self_collision=True, kp=100.0
    )
    alone = controllers.SingleStepAvoidance(
        robot, obstacles=[], points=[], geometry="collision", self_collision=True, kp=100.0
    )
    capsules = controllers.SingleStepAvoidance(
        robot, obstacles=[table], points=[], geometry="capsules", self_collision=True, kp=100.0
    )
    assert isinstance(hulls.gatekeeper, Gatekeeper)
    shapes = CollisionPairs(robot, [table], self_collision=True)  # no look-ahead witnesses
    assert hulls.gatekeeper.verifier.geometry.count == shapes.count < hulls.n_pairs
    assert np.sum(hulls.gatekeeper.verifier.geometry.own) == np.sum(shapes.own) == 9
    assert isinstance(alone.gatekeeper, Gatekeeper)  # the self pairs alone
    assert capsules.gatekeeper is None
