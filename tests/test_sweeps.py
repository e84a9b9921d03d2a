"""Sweeps: variants, random layouts, Dask against the serial loop, streaming and resume, CLI."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import interruptible
from fast import examples
from hypothesis import given, settings
from hypothesis import strategies as st

import robots
from avoidance import Circle, Shifted, Wall, path_centre
from controllers import InvalidParameter, run, scenarios
from controllers.cli import main, parse_grid
from controllers.experiments.sweeps import TIMING_COLUMNS, SweepInterrupted, markdown_summary, sweep
from controllers.experiments.variants import (
    RANDOM_LIMITS,
    apply_variant,
    grid_variants,
    random_variants,
)

FIG4_7 = scenarios.get("fig4_7")
FIG4_12 = scenarios.get("fig4_12")
ARMGUARD = [sys.executable, "-m", "controllers.cli"]


def untimed(rows):
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


# ----------------------------------------------------------------------------- variants
def test_grid_is_every_combination_with_the_last_parameter_fastest():
    v = grid_variants({"kp": [1.0, 2.0], "dt": [0.001, 0.002, 0.004]}, FIG4_7)
    assert len(v) == 6
    assert [x["kp"] for x in v] == [1.0, 1.0, 1.0, 2.0, 2.0, 2.0]
    assert [x["dt"] for x in v] == [0.001, 0.002, 0.004] * 2


def test_an_unknown_parameter_is_named_with_the_valid_ones():
    with pytest.raises(InvalidParameter, match=r"kq.*kp"):
        grid_variants({"kq": [1.0]}, FIG4_7)
    with pytest.raises(InvalidParameter, match="at least one value"):
        grid_variants({"kp": []}, FIG4_7)


def test_a_wall_variant_moves_and_turns_the_first_wall():
    sc, kwargs = apply_variant(FIG4_7, {"wall_offset": 0.4, "wall_angle": 0.3, "kp": 90.0})
    assert kwargs == {"kp": 90.0}
    wall = sc.walls[0]
    np.testing.assert_allclose(wall.normal, [math.cos(0.3), math.sin(0.3), 0.0], atol=1e-15)
    p = np.array([0.7, 0.2, 0.0])
    assert wall.distance(p) == pytest.approx(p @ wall.normal - 0.4, abs=1e-15)
    assert FIG4_7.walls[0].offset == 0.3  # the registered scenario is untouched
    with pytest.raises(InvalidParameter, match="unit normal"):
        apply_variant(FIG4_7, {"wall_nx": 2.0})
    with pytest.raises(InvalidParameter, match="static wall"):
        apply_variant(scenarios.get("sphere_obstacle"), {"wall_offset": 0.3})


def test_a_centre_variant_translates_the_path_exactly():
    sc, _ = apply_variant(FIG4_7, {"centre_x": 0.6, "centre_y": -0.05})
    assert isinstance(sc.path, Shifted)
    np.testing.assert_allclose(path_centre(sc.path), [0.6, -0.05, 0.0], atol=1e-12)
    for t in np.linspace(0.0, FIG4_7.path.duration, 17):
        p0, v0, a0 = FIG4_7.path.sample(t)
        p1, v1, a1 = sc.path.sample(t)
        np.testing.assert_allclose(p1 - p0, [0.1, -0.05, 0.0], atol=1e-12)
        np.testing.assert_array_equal(v1, v0)
        np.testing.assert_array_equal(a1, a0)


def test_start_state_and_tuning_variants():
    sc, _ = apply_variant(FIG4_7, {"q0_2": 0.2})
    assert sc.q0 == (0.0, 0.2)
    _, kw = apply_variant(FIG4_7, {"safety_distance": 0.01, "horizon": 8.0})
    assert kw["settings"].safety_distance == 0.01
    assert kw["settings"].horizon == 8 and isinstance(kw["settings"].horizon, int)
    _, kw = apply_variant(FIG4_7, {"method": "single-step", "braking_deceleration": 3.0})
    assert kw["settings"].braking_deceleration == 3.0
    with pytest.raises(InvalidParameter, match="horizon"):
        apply_variant(FIG4_7, {"method": "single-step", "horizon": 8})
    with pytest.raises(InvalidParameter, match="method"):
        apply_variant(FIG4_7, {"method": "global-clip", "safety_distance": 0.01})
    with pytest.raises(InvalidParameter, match="safety_distance"):
        apply_variant(FIG4_7, {"safety_distance": -1.0})


def test_a_variant_runs_what_the_same_scenario_built_by_hand_runs():
    row = sweep(
        FIG4_7,
        grid={"wall_offset": [0.35], "centre_x": [0.55], "kp": [90.0]},
        method="single-step",
        workers=0,
        frame=False,
    )[0]
    by_hand = dataclasses.replace(
        FIG4_7,
        walls=(Wall((1.0, 0.0, 0.0), 0.35),),
        path=Circle((0.55, 0.0, 0.0), 0.25, 8.0),
    )
    m = run(by_hand, "single-step", kp=90.0).metrics
    for key in (
        "max_penetration",
        "min_clearance",
        "max_deviation",
        "rms_tracking_error",
        "peak_torque",
    ):
        assert row[key] == pytest.approx(m[key], abs=1e-9), key


# ----------------------------------------------------------------------------- random layouts
def _check_layout(sc, v):
    robot = robots.load(sc.robot)
    n = np.array([v["wall_nx"], v["wall_ny"], v["wall_nz"]])
    assert np.linalg.norm(n) == pytest.approx(1.0, abs=1e-12)
    turn = math.acos(min(1.0, n @ sc.walls[0].normal))
    assert turn <= math.hypot(RANDOM_LIMITS["wall_turn"], RANDOM_LIMITS["wall_tilt"]) + 1e-9
    layout, _ = apply_variant(sc, v)
    samples = layout.path.sample_many(np.linspace(0.0, sc.path.duration, 200))[0]
    for p in samples:  # every point reachable on the scenario's branch, off the boundary
        q = robot.analytic.ik_branch(p, sc.branch or ("plus" if robot.nq == 2 else "elbow_up"))
        np.testing.assert_allclose(robot.ee_position(q), p, atol=1e-9)
    along = samples @ n - v["wall_offset"]
    cut = np.mean(along < 0.0)
    assert 0.0 < cut < 0.75  # the wall cuts the path, and leaves most of it free
    q0 = np.array([v[f"q0_{i + 1}"] for i in range(robot.nq)])
    assert np.all(np.abs(q0 - np.zeros(robot.nq)) <= RANDOM_LIMITS["start_spread"])
    assert robot.ee_position(q0) @ n - v["wall_offset"] >= RANDOM_LIMITS["start_clearance"]


@settings(max_examples=examples(20), deadline=None)
@given(seed=st.integers(0, 2**31 - 1), arm=st.sampled_from(["fig4_7", "fig4_12"]))
def test_random_layouts_are_reachable_cut_the_path_and_start_clear(seed, arm):
    sc = scenarios.get(arm)
    for v in random_variants(sc, 3, seed):
        _check_layout(sc, v)


def test_random_layouts_are_seeded_and_independent_of_the_count():
    a = random_variants(FIG4_12, 5, 11)
    assert a == random_variants(FIG4_12, 5, 11)
    assert a[3:] == random_variants(FIG4_12, 2, 11, start=3)
    assert a[:2] == random_variants(FIG4_12, 2, 11)
    assert a != random_variants(FIG4_12, 5, 12)
    assert len({v["wall_offset"] for v in a}) == 5
    assert all(v["centre_z"] == FIG4_7.path.center[2] for v in random_variants(FIG4_7, 5, 1))


def test_random_layouts_need_a_thesis_arm_and_a_wall():
    with pytest.raises(InvalidParameter, match="thesis arm"):
        random_variants(scenarios.get("panda_wall"), 2)
    with pytest.raises(InvalidParameter, match="static"):
        random_variants(scenarios.get("sphere_obstacle"), 2)
    with pytest.raises(InvalidParameter, match="random"):
        random_variants(FIG4_7, -1)


# ----------------------------------------------------------------------------- execution
def test_two_dask_workers_give_the_serial_table_bit_for_bit_and_record_failures():
    kwargs = dict(
        grid={"kp": [80.0, 95.0, 110.0, -1.0]}, random=2, seed=5, method="single-step", frame=False
    )
    serial = sweep(FIG4_7, workers=0, **kwargs)
    parallel = sweep(FIG4_7, workers=2, **kwargs)
    assert len(serial) == 8
    assert [r["variant"] for r in parallel] == list(range(8))
    assert untimed(parallel) == untimed(serial)
    failed = [r for r in serial if r["status"] == "error"]
    assert [r["kp"] for r in failed] == [-1.0, -1.0]
    assert all("kp" in r["error"] and r["max_penetration"] is None for r in failed)
    ok = [r for r in serial if r["status"] == "ok"]
    assert len(ok) == 6 and len({r["max_deviation"] for r in ok}) == 6  # they did differ
    assert all(r["median_tick_time"] > 0 for r in ok)


def test_a_sweep_runs_unchanged_on_an_existing_cluster_by_its_address():
    from dask.distributed import LocalCluster

    kwargs = dict(grid={"kp": [80.0, 95.0]}, method="single-step", frame=False)
    with LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=True,
        dashboard_address="127.0.0.1:0",
        silence_logs=50,
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        remote = sweep(FIG4_7, scheduler=cluster.scheduler_address, **kwargs)
        assert len(cluster.scheduler.workers) == 1  # the sweep left the cluster up
    assert untimed(remote) == untimed(sweep(FIG4_7, workers=0, **kwargs))


def test_an_interrupted_sweep_keeps_its_rows_and_resume_runs_only_the_rest(tmp_path, monkeypatch):
    import controllers.experiments.sweeps as sweeps

    grid = {"kp": [70.0, 80.0, 90.0, 100.0, 110.0]}
    common = dict(grid=grid, method="single-step", workers=0, frame=False, figures=False)

    def stop_after_two(done, total):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted) as info:
        sweep(FIG4_7, out=tmp_path, progress=stop_after_two, **common)
    assert (info.value.done, info.value.total) == (2, 5)
    lines = (tmp_path / "results.jsonl").read_text().splitlines()
    assert [json.loads(x)["variant"] for x in lines] == [0, 1]
    assert (tmp_path / "results.csv").read_text().count("\n") == 3  # header + 2 rows
    with open(tmp_path / "results.jsonl", "a") as fh:
        fh.write('{"variant": 2, "kp": 9')  # a line torn by the interruption
    with pytest.raises(InvalidParameter, match="resume"):
        sweep(FIG4_7, out=tmp_path, **common)  # neither resume nor overwrite
    with pytest.raises(InvalidParameter, match="same sweep"):
        sweep(FIG4_7, out=tmp_path, resume=True, **{**common, "grid": {"kp": [1.0]}})
    ran = []
    real = sweeps.run_variant
    monkeypatch.setattr(
        sweeps, "run_variant", lambda sc, v: ran.append(v["variant"]) or real(sc, v)
    )
    rows = sweep(FIG4_7, out=tmp_path, resume=True, **common)
    assert ran == [2, 3, 4]
    assert [r["variant"] for r in rows] == [0, 1, 2, 3, 4]
    monkeypatch.setattr(sweeps, "run_variant", real)
    fresh = sweep(FIG4_7, **common)
    assert untimed(rows) == untimed(fresh)
    saved = [json.loads(x) for x in (tmp_path / "results.jsonl").read_text().splitlines()]
    assert untimed(saved) == untimed(fresh)


def test_the_markdown_summary_names_the_worst_variant():
    rows = [
        {
            "variant": 0,
            "kp": 1.0,
            "status": "ok",
            "error": "",
            "max_penetration": 0.0,
            "min_clearance": 0.01,
            "max_deviation": 0.02,
            "rms_tracking_error": 0.01,
            "peak_torque": 3.0,
            "solver_failures": 0,
            "median_tick_time": 5e-5,
        },
        {
            "variant": 1,
            "kp": 2.0,
            "status": "ok",
            "error": "",
            "max_penetration": 0.003,
            "min_clearance": -0.003,
            "max_deviation": 0.01,
            "rms_tracking_error": 0.005,
            "peak_torque": 4.0,
            "solver_failures": 2,
            "median_tick_time": 6e-5,
        },
        {"variant": 2, "kp": -1.0, "status": "error", "error": "InvalidParameter: kp"},
    ]
    text = markdown_summary(
        rows, {"scenario": "x", "robot": "y", "variants": 3, "grid": {"kp": [1, 2, -1]}}
    )
    assert "worst penetration: 3.000 mm (variant 1)" in text
    assert "worst deviation from the clipped reference: 20.00 mm (variant 0)" in text
    assert "1 failed" in text and "variant 2: InvalidParameter: kp" in text
    assert "fallback ticks, all variants: 2" in text


def test_bad_sweep_arguments_are_named():
    with pytest.raises(InvalidParameter, match="workers"):
        sweep(FIG4_7, grid={"kp": [1.0]}, workers=-1)
    with pytest.raises(InvalidParameter, match="workers"):
        sweep(FIG4_7, grid={"kp": [1.0]}, workers=2, scheduler="tcp://127.0.0.1:1")
    with pytest.raises(InvalidParameter, match="resume"):
        sweep(FIG4_7, grid={"kp": [1.0]}, resume=True)
    with pytest.raises(InvalidParameter, match="method"):
        sweep(FIG4_7, grid={"kp": [1.0]}, method="fast")


def test_a_dataframe_when_pandas_is_installed():
    pd = pytest.importorskip("pandas")
    table = sweep(FIG4_7, grid={"kp": [-1.0]}, workers=0)
    assert isinstance(table, pd.DataFrame)
    assert table.loc[0, "status"] == "error"


# ----------------------------------------------------------------------------- the command
def test_parse_grid_types_the_values():
    assert parse_grid(["kp=35,95.5", "method=local,single-step", "saturate=true,False"]) == {
        "kp": [35, 95.5],
        "method": ["local", "single-step"],
        "saturate": [True, False],
    }
    for bad in (["kp"], ["kp="], ["=1"], ["kp=1", "kp=2"]):
        with pytest.raises(InvalidParameter, match="--grid"):
            parse_grid(bad)


def test_armguard_sweep_writes_every_table_and_the_figure(tmp_path, capsys):
    code = main(
        [
            "sweep",
            "fig4_7",
            "--method",
            "single-step",
            "--grid",
            "kp=80,95",
            "--workers",
            "0",
            "--out",
            str(tmp_path),
            "--no-progress",
        ]
    )
    assert code == 0
    folder = tmp_path / "fig4_7" / "sweep"
    out = capsys.readouterr().out
    assert "worst penetration" in out and "results.csv" in out
    csv_lines = (folder / "results.csv").read_text().splitlines()
    assert len(csv_lines) == 3 and csv_lines[0].startswith("variant,kp,method,status")
    assert (folder / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    pd = pytest.importorskip("pandas")
    table = pd.read_parquet(folder / "results.parquet")
    saved = [json.loads(x) for x in (folder / "results.jsonl").read_text().splitlines()]
    assert table["max_deviation"].tolist() == [r["max_deviation"] for r in saved]
    assert (
        main(
            [
                "sweep",
                "fig4_7",
                "--grid",
                "kp=80",
                "--workers",
                "0",
                "--out",
                str(tmp_path),
                "--no-progress",
            ]
        )
        == 2
    )  # results there: --resume or --overwrite
    assert "--overwrite" in capsys.readouterr().err
    assert main(["sweep", "fig4_7", "--grid", "kq=1", "--out", str(tmp_path)]) == 2
    assert main(["sweep", "fig4_7", "--out", str(tmp_path)]) == 2  # nothing to sweep


def test_armguard_sweep_ctrl_c_then_resume(tmp_path):
    args = [
        *ARMGUARD,
        "sweep",
        "fig4_7",
        "--method",
        "single-step",
        "--grid",
        "kp=60,70,80,90,100,110",
        "--workers",
        "0",
        "--out",
        str(tmp_path),
        "--no-progress",
        "--no-plot",
    ]
    results = tmp_path / "fig4_7" / "sweep" / "results.jsonl"
    proc = subprocess.Popen(
        args,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        preexec_fn=interruptible,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if results.exists() and results.read_text().count("\n") >= 1:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "sweep interrupted" in out and "--resume" in out
    done = [json.loads(x)["variant"] for x in results.read_text().splitlines()]
    assert 1 <= len(done) < 6
    again = subprocess.run([*args, "--resume"], capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    rows = [json.loads(x) for x in results.read_text().splitlines()]
    assert sorted(r["variant"] for r in rows) == list(range(6))
    assert all(r["status"] == "ok" for r in rows)
    assert Path(tmp_path / "fig4_7" / "sweep" / "results.md").read_text().count("| ok |") == 6
