"""The adversarial search: it finds what goes in, counts only starts a brake keeps clear, writes
cases that replay, and resumes to the same search."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

import controllers
from avoidance.paths import Hold
from avoidance.points import point_clearances
from controllers.experiments.falsify import DURATION, case_from, dimensions, falsify
from controllers.scenarios.registry import get


@pytest.fixture(scope="module")
def thesis_law(tmp_path_factory):
    out = tmp_path_factory.mktemp("falsify")
    return falsify("fig4_7", "thesis-local", budget=24, seed=0, out=out), out


def test_the_search_fails_the_thesis_law_and_writes_cases_that_replay(thesis_law):
    """The thesis's 10 ms local law goes into the wall from starts a plain brake keeps clear,
    within 24 cases; the worst, written as a scenario file, replays to the same clearance."""
    result, out = thesis_law
    assert len(result.rows) == 24 and result.viable >= 5
    assert result.penetrating, "the search found no case where the thesis law goes in"
    worst_row, _ = result.worst[0]
    assert worst_row["min_clearance"] < -0.01
    replay = controllers.run(str(result.files[0]))  # the file alone: method, start, walls...
    assert replay.metadata["method"] == "thesis-local"
    assert replay.metrics["min_clearance"] == pytest.approx(worst_row["min_clearance"], abs=1e-12)
    assert "viable" in (out / "falsify.md").read_text()


def test_a_viable_case_is_one_the_plain_brake_keeps_clear(thesis_law):
    result, _ = thesis_law
    for row in result.rows:
        if not row["viable"]:
            assert row["why"]
            continue
        case, info = case_from(get("fig4_7"), row["x"])
        brake = controllers.run(case, method="plain-brake")
        robot = case.load_robot()
        assert brake.metrics["min_clearance"] >= 0.0  # the cell's wall and the adversarial one
        assert info["brake_clearance"] == pytest.approx(row["brake_clearance"], abs=1e-12)
        lo, hi = robot.lower_position_limit, robot.upper_position_limit
        assert np.all((brake.q >= lo) & (brake.q <= hi))
        assert np.abs(brake.v[-1]).max() <= 1e-2  # at rest by the end
        # the adversarial wall is 0-20 mm past where the brake comes closest
        wall = case.walls[-1]
        margin = point_clearances(robot, brake.q, [wall], None).min()
        assert 0.0 <= margin <= 0.02 + 1e-12


def test_on_a_heavier_plant_the_witness_brake_observes_what_the_model_misses():
    """The mismatched CRS arm (+20 % mass, friction, a tick late): the plain brake compensates
    the model's gravity and the arm sinks; with the on-line forms' observer it comes to rest,
    which is what makes a start viable there (the state starts at rest, so the run is only
    the brake holding the arm)."""
    sc = get("fig4_12")
    robot = sc.load_robot()
    q0 = 0.5 * (robot.lower_position_limit + robot.upper_position_limit) + 0.3
    still = Hold(robot.ee_position(q0), DURATION)
    held = dataclasses.replace(sc, q0=tuple(q0), v0=(0.0,) * robot.nv, hold=0.0, path=still)
    plain = controllers.run(held, method="plain-brake", plant="mismatch")
    observed = controllers.run(held, method="observed-brake", plant="mismatch")
    exact = controllers.run(held, method="plain-brake")
    assert np.abs(exact.v[-1]).max() < 1e-6
    assert np.abs(plain.v[-1]).max() > 0.02  # sinking
    assert np.abs(observed.v[-1]).max() < 1e-2


def test_a_resumed_search_is_the_search(tmp_path):
    first = falsify("fig4_7", "thesis-local", budget=10, seed=3, out=tmp_path)
    again = falsify("fig4_7", "thesis-local", budget=16, seed=3, out=tmp_path, resume=True)
    fresh = falsify("fig4_7", "thesis-local", budget=16, seed=3)
    assert [r["x"] for r in again.rows[:10]] == [r["x"] for r in first.rows]
    assert [r["x"] for r in again.rows] == [r["x"] for r in fresh.rows]
    assert [r["score"] for r in again.rows] == [r["score"] for r in fresh.rows]
    assert len((tmp_path / "falsify.jsonl").read_text().splitlines()) == 16
    with pytest.raises(controllers.InvalidParameter, match="resume"):
        falsify("fig4_7", "thesis-local", budget=12, seed=4, out=tmp_path, resume=True)


def test_the_gated_forms_hold_where_the_search_looks():
    """A short search of the look-ahead form on the same cell: it has viable cases, none in."""
    result = falsify("fig4_7", "local", budget=12, seed=1)
    assert result.viable >= 3 and not result.penetrating


def test_a_case_is_built_from_the_unit_box():
    sc = get("fig4_7")
    robot = sc.load_robot()
    assert dimensions(robot) == robot.nq + robot.nv + 7
    with pytest.raises(controllers.InvalidParameter, match="x"):
        case_from(sc, np.zeros(3))


def test_armguard_falsify_exits_1_when_a_case_goes_in(tmp_path):
    cmd = [
        sys.executable,
        "-m",
        "controllers.cli",
        "falsify",
        "fig4_7",
        "--method",
        "thesis-local",
        "--budget",
        "12",
        "--out",
        str(tmp_path),
        "--no-progress",
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 1, done.stderr
    assert "replay: armguard run" in done.stdout
    assert (tmp_path / "fig4_7" / "falsify" / "worst_1.toml").exists()
