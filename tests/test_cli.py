"""The armguard command through its installed entry point, in a subprocess."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

import robots
from robots.analytic import PlanarTwoLink
from robots.crosscheck import crosscheck, random_states


def _armguard(*args: str) -> subprocess.CompletedProcess:
    exe = shutil.which("armguard")
    cmd = [exe] if exe else [sys.executable, "-m", "controllers.cli"]
    return subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=300)


def test_check_passes_and_prints_the_table():
    run = _armguard("check", "--states", "50")
    assert run.returncode == 0, run.stderr
    assert "all quantities agree" in run.stdout
    assert run.stdout.count("| yes |") == 2 * 9
    assert "(+20.0000, +0.0000, +10.0000) in" in run.stdout  # CRS start point of Fig 4.12


def test_robots_lists_the_catalogue():
    run = _armguard("robots")
    assert run.returncode == 0
    names = [line.split()[0] for line in run.stdout.splitlines()]
    assert names == robots.available()


@pytest.mark.parametrize(
    "args", [("fly",), ("check", "--states", "0"), ("check", "--states", "many"), ()]
)
def test_bad_usage_is_one_line_and_exit_code_2(args):
    run = _armguard(*args)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("armguard: error:")
    assert "Traceback" not in run.stderr


def test_crosscheck_detects_a_wrong_model():
    """A closed form with a 10 % heavier link 2 is caught (the check can fail)."""
    robot = robots.load("planar_2link")
    import numpy as np

    states = random_states(20, 2, np.random.default_rng(0))
    good = {r.quantity: r for r in crosscheck(robot, robots.analytic.planar_2link, states)}
    bad = {r.quantity: r for r in crosscheck(robot, PlanarTwoLink(m2=1.1), states)}
    assert all(r.passed(1e-9) for r in good.values())
    assert not bad["mass_matrix"].passed(1e-3) and not bad["gravity"].passed(1e-3)
    assert bad["fk"].passed(1e-9)  # kinematics unchanged


def test_list_shows_every_scenario():
    from controllers import scenarios

    run = _armguard("list")
    assert run.returncode == 0
    assert [line.split()[0] for line in run.stdout.splitlines()] == scenarios.names()


def test_run_writes_metrics_equal_to_the_api(tmp_path):
    import json

    import controllers

    run = _armguard("run", "fig4_5", "--method", "global-optimize", "--out", str(tmp_path))
    assert run.returncode == 0, run.stderr
    assert "max penetration" in run.stdout
    written = json.loads((tmp_path / "fig4_5" / "metrics.json").read_text())
    api = controllers.run("fig4_5", "global-optimize").metrics
    for key in ("max_penetration", "max_deviation", "rms_tracking_error", "peak_torque"):
        assert written["metrics"][key] == pytest.approx(api[key], rel=1e-9, abs=1e-12)
    back = controllers.SimulationResult.load(tmp_path / "fig4_5" / "trajectory.npz")
    assert back.q.shape[1] == 2


@pytest.mark.parametrize(
    "args",
    [
        ("run", "fig9"),
        ("run", "fig4_5", "--method", "magic"),
        ("run", "fig4_5", "--kp", "-3"),
        ("run", "fig4_5", "--geometry", "capsules"),
    ],
)
def test_run_bad_input_is_one_line_and_exit_code_2(args):
    run = _armguard(*args)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("armguard: error:"), run.stderr


def test_run_writes_real_figures_and_the_api_s_metrics(tmp_path):
    import json

    import matplotlib.image

    import controllers

    quiet = ("--method", "thesis-local", "--no-plot", "--out", str(tmp_path / "quiet"))
    run = _armguard("run", "fig4_12", *quiet)
    assert run.returncode == 0, run.stderr
    assert not list((tmp_path / "quiet" / "fig4_12").glob("*.png"))
    written = json.loads((tmp_path / "quiet" / "fig4_12" / "metrics.json").read_text())
    api = controllers.run("fig4_12", "thesis-local").metrics
    assert written["metrics"]["max_deviation"] == pytest.approx(api["max_deviation"], rel=1e-9)
    run = _armguard("run", "fig4_12", "--out", str(tmp_path))  # the scenario's method: local
    assert run.returncode == 0, run.stderr
    assert "median tick time" in run.stdout and "fallback ticks" in run.stdout
    folder = tmp_path / "fig4_12"
    written = json.loads((folder / "metrics.json").read_text())
    assert written["metadata"]["method"] == "local"
    assert written["metrics"]["max_penetration"] <= 0.05e-3
    sizes = {
        "path.png": (550, 1200),
        "clearance.png": (450, 800),
        "joints.png": (600, 800),
        "solver.png": (500, 800),
    }
    for name, (h, w) in sizes.items():
        image = matplotlib.image.imread(folder / name)
        assert image.shape[:2] == (h, w), name
        assert image[..., :3].std() > 0.05, f"{name} is blank"


def test_compare_writes_the_table_equal_to_the_api(tmp_path):
    import json

    import matplotlib.image

    import controllers

    run = _armguard("compare", "fig4_12", "--sweep", "no", "--out", str(tmp_path))
    assert run.returncode == 0, run.stderr
    assert "armguard local QP" in run.stdout and "thesis global" in run.stdout
    folder = tmp_path / "fig4_12"
    rows = json.loads((folder / "compare.json").read_text())["rows"]
    assert [r["method"] for r in rows] == [
        "global-clip",
        "thesis-local",
        "global-optimize",
        "local",
    ]
    local = controllers.run("fig4_12", "local").metrics
    assert rows[3]["max_deviation_m"] == pytest.approx(local["max_deviation"], rel=1e-9)
    assert rows[3]["max_penetration_m"] <= 0.05e-3 < rows[1]["max_penetration_m"]
    assert (folder / "compare.md").read_text().count("\n") >= 6
    assert matplotlib.image.imread(folder / "compare.png")[..., :3].std() > 0.05
    bad = _armguard("compare", "fig9")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def test_run_with_the_planner_in_a_worker_is_the_same_run(tmp_path):
    import json

    import controllers

    run = _armguard("run", "fig4_12", "--planner", "worker", "--no-plot", "--out", str(tmp_path))
    assert run.returncode == 0, run.stderr
    written = json.loads((tmp_path / "fig4_12" / "metrics.json").read_text())
    api = controllers.run("fig4_12").metrics  # inline
    for key in ("max_penetration", "max_deviation", "rms_tracking_error", "plans"):
        assert written["metrics"][key] == api[key]
    assert written["metrics"]["plans"] > 250 and written["metrics"]["ticks_without_plan"] == 10
    assert "median plan time" in run.stdout and "oldest plan tracked | 19 ms" in run.stdout


def test_run_on_a_mismatched_plant_is_the_api_s_run(tmp_path):
    import json

    import controllers

    run = _armguard(
        "run", "fig4_12", "--method", "single-step", "--plant", "mismatch", "--no-plot",
        "--out", str(tmp_path),
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert "plant mismatch" in run.stdout
    written = json.loads((tmp_path / "fig4_12" / "metrics.json").read_text())
    api = controllers.run("fig4_12", "single-step", plant="mismatch")
    assert written["metrics"]["max_deviation"] == api.metrics["max_deviation"]
    assert written["metadata"]["plant"] == api.metadata["plant"]
    assert written["metadata"]["plant"]["mass_scale"] == 1.2
    assert written["metadata"]["plant"]["delay"] == 1
    bad = _armguard("run", "fig4_12", "--plant", "heavy")
    assert bad.returncode == 2 and "--plant" in bad.stderr


def test_compare_puts_the_exact_and_the_mismatched_runs_side_by_side(tmp_path):
    import json

    run = _armguard("compare", "fig4_12", "--plant", "mismatch", "--out", str(tmp_path))
    assert run.returncode == 0, run.stderr
    rows = json.loads((tmp_path / "fig4_12" / "compare.json").read_text())["rows"]
    pairs = {(r["method"], r["plant"]): r for r in rows}
    methods = ["global-clip", "thesis-local", "global-optimize", "local", "single-step"]
    assert set(pairs) == {(m, p) for m in methods for p in ("exact", "mismatch")}
    for m in ("local", "single-step"):  # the on-line forms, with their observer
        exact, heavy = pairs[(m, "exact")], pairs[(m, "mismatch")]
        assert heavy["max_deviation_m"] <= 1.5 * exact["max_deviation_m"] + 1e-3
    assert "| plant |" in run.stdout and "| mismatch |" in run.stdout


def test_version_is_the_distribution_s():
    from importlib.metadata import version

    run = _armguard("--version")
    assert run.returncode == 0 and run.stdout.strip() == f"armguard {version('armguard')}"


@pytest.mark.parametrize("command", ["", "check", "robots", "list", "run", "compare", "sweep"])
def test_help_is_plain_text_and_ends_with_examples(command):
    """No reStructuredText markup; every help ends with examples of that very command."""
    done = _armguard(*([command] if command else []), "--help")
    assert done.returncode == 0, done.stderr
    text = done.stdout
    assert "``" not in text and ":mod:" not in text and ":func:" not in text
    examples = text[text.index("examples:") :]
    assert f"armguard {command}".rstrip() in examples


def test_run_with_capsules_is_the_api_s_run_with_them(tmp_path):
    import json
    from dataclasses import replace

    import controllers

    args = ("run", "panda_fold", "--geometry", "capsules", "--no-plot", "--out", str(tmp_path))
    run = _armguard(*args)
    assert run.returncode == 0, run.stderr
    written = json.loads((tmp_path / "panda_fold" / "metrics.json").read_text())["metrics"]
    sc = replace(controllers.scenarios.get("panda_fold"), geometry="capsules")
    api = controllers.run(sc).metrics
    hulls = controllers.run("panda_fold").metrics
    key = "min_geometry_clearance"
    assert written[key] == pytest.approx(api[key], rel=1e-9)
    assert abs(written[key] - hulls[key]) > 1e-3  # the capsules keep more room: another run


def test_list_methods_marks_the_baselines():
    from controllers.experiments.methods import method, method_names

    out = _armguard("list", "--methods")
    assert out.returncode == 0, out.stderr
    rows = {line.split()[0]: line for line in out.stdout.splitlines()}
    assert set(rows) == set(method_names())
    for name, line in rows.items():
        assert (" baseline " in line) == method(name).baseline, line
    assert method("horizon").baseline and not method("local").baseline
