"""Scenario files: every built-in scenario written out and read back into the same run.

The oracle for "the same scenario" is behaviour, not the writer's own data: the path's samples,
every obstacle's distance terms at random points and times, and the run itself, compared bit for
bit (``np.array_equal``) with the registered scenario's.
"""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest
import tomllib
from fast import examples
from hypothesis import given, settings
from hypothesis import strategies as st

import robots
from avoidance import Box, Capsule, ConvexMesh, Cylinder, Sphere, Wall
from avoidance.motions import ConstantVelocity, Ramp, Sinusoid
from controllers import run, scenarios
from controllers.cli import main
from controllers.experiments.scenario_data import FieldError, scenario_data
from controllers.experiments.scenario_files import (
    ScenarioFileError,
    read_scenario,
    resolve_scenario,
    scenario_from_text,
    scenario_text,
    write_scenario,
)
from controllers.experiments.toml_text import dumps, key_lines

ROOT = Path(__file__).resolve().parent.parent
NAMES = scenarios.names()
BEHAVIOUR = {"path", "walls", "orientation"}  # compared by what they do, the rest by ==


def _same_path(a, b) -> None:
    assert type(a) is type(b)
    times = np.linspace(-0.1, a.duration + 0.1, 301)
    for x, y in zip(a.sample_many(times), b.sample_many(times), strict=True):
        assert np.array_equal(x, y)


def _same_obstacles(a, b, duration: float) -> None:
    rng = np.random.default_rng(7)
    assert [type(o) for o in a] == [type(o) for o in b]
    for x, y in zip(a, b, strict=True):
        assert x.name == y.name and x.moving == y.moving
        p, pd, pdd = (rng.normal(0.4, 0.3, (40, 3)) for _ in range(3))
        radius = rng.uniform(0.0, 0.05, 40)
        for t in np.linspace(0.0, duration, 23):
            for u, w in zip(
                x.distance_terms_many(p, pd, pdd, t, radius),
                y.distance_terms_many(p, pd, pdd, t, radius),
                strict=True,
            ):
                assert np.array_equal(u, w)


def _same_scenario(a: scenarios.Scenario, b: scenarios.Scenario) -> None:
    for f in dataclasses.fields(scenarios.Scenario):
        if f.name not in BEHAVIOUR:
            assert getattr(a, f.name) == getattr(b, f.name), f.name
    _same_path(a.path, b.path)
    _same_obstacles(a.walls, b.walls, a.duration)
    if a.orientation is None:
        assert b.orientation is None
    else:
        for t in (0.0, 1.0):
            assert np.array_equal(a.orientation.at(t), b.orientation.at(t))
        for key in ("weights", "kp", "kv", "scale"):
            assert np.array_equal(getattr(a.orientation, key), getattr(b.orientation, key))


@pytest.mark.parametrize("name", NAMES)
def test_every_builtin_scenario_reads_back_the_same(name):
    sc = scenarios.get(name)
    text = scenario_text(sc)
    back = scenario_from_text(text)
    _same_scenario(sc, back)
    assert scenario_text(back) == text  # a fixed point
    assert tomllib.loads(text)["name"] == name


@pytest.mark.parametrize("name", NAMES)
def test_every_builtin_scenario_runs_bit_for_bit_from_its_file(name, tmp_path):
    """The single-step form on every scenario (fast); the scenario's own method where cheap.

    The first second of each (the whole plan of a global method, made before the motion;
    the file's objects are compared whole above), and all of ``moving_wall``, whose wall
    starts to move at 2 s.
    """
    sc = scenarios.get(name)
    path = write_scenario(sc, tmp_path / f"{name}.toml")
    methods = ["single-step"] + ([sc.method] if sc.method.startswith("global") else [])
    methods += ["local"] if name == "moving_wall" else []  # its Ramp in the look-ahead rows
    ticks = None if name == "moving_wall" else 1000
    for method in methods:
        mine, theirs = _run(sc, method, ticks), _run(str(path), method, ticks)
        for key in ("t", "q", "v", "tau"):
            assert np.array_equal(getattr(mine, key), getattr(theirs, key)), (method, key)
        assert theirs.metadata["scenario"] == name


def _run(scenario, method: str, ticks: int | None):
    """``run``, stopped after ``ticks`` ticks as a Ctrl-C stops it (None: the whole run)."""

    def stop(done: int, total: int) -> None:
        if ticks is not None and done >= ticks:
            raise KeyboardInterrupt

    return run(scenario, method, progress=stop, on_interrupt="return")


def test_export_then_run_on_the_command_line_gives_the_same_figures(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["export", "fig4_12"]) == 0
    Path("cell.toml").write_text(capsys.readouterr().out)
    args = ["--method", "single-step", "--no-plot", "--no-progress"]
    assert main(["run", "cell.toml", *args, "--out", "a"]) == 0
    assert main(["run", "fig4_12", *args, "--out", "b"]) == 0
    a, b = (json.loads(Path(f"{d}/fig4_12/metrics.json").read_text())["metrics"] for d in "ab")
    timing = {k for k in a if "time" in k}
    assert {k: v for k, v in a.items() if k not in timing} == {
        k: v for k, v in b.items() if k not in timing
    }


CELL = """\
name = "my_cell"
robot = "{urdf}"
tool_frame = "tool"
kp = 100.0
method = "single-step"
hold = 0.5

[path]
kind = "sequence"

[[path.parts]]
kind = "line"
start = [1.2, 0.3, 0.0]
end = [1.2, -0.3, 0.0]
duration = 1.0

[[path.parts]]
kind = "hold"
point = [1.2, -0.3, 0.0]
duration = 0.5

[[obstacles]]
kind = "wall"
normal = [-1.0, 0.0, 0.0]
name = "advancing wall"

[obstacles.offset]
kind = "constant_velocity"
start = -2.6
velocity = 0.05
t0 = 0.5

[[obstacles]]
kind = "sphere"
radius = 0.05
[obstacles.center]
kind = "sinusoid"
mean = [2.9, 0.0, 0.0]
amplitude = [0.0, 0.2, 0.0]
period = 2.0

[[obstacles]]
kind = "box"
center = [2.8, 0.0, 0.0]
half_extents = [0.05, 0.1, 0.1]
rotation = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]

[[obstacles]]
kind = "capsule"
a = [2.8, 0.5, -0.1]
b = [2.8, 0.5, 0.1]
radius = 0.03
[obstacles.motion]
kind = "ramp"
start = [0.0, 0.0, 0.0]
end = [0.0, -0.1, 0.0]
t0 = 0.5
t1 = 1.5
smooth = true

[[obstacles]]
kind = "cylinder"
center = [2.8, -0.5, 0.0]
axis = [0.0, 0.0, 2.0]
radius = 0.04
half_length = 0.1

[[obstacles]]
kind = "convex_mesh"
vertices = [[2.9, 0, 0], [3.0, 0, 0], [2.9, 0.1, 0], [2.9, 0, 0.1]]

[[points]]
frame = "link2"
radius = 0.01

[[points]]
frame = "tool"

[settings.reactive]
safety_distance = 0.002
"""


def _cell(tmp_path: Path) -> Path:
    urdf = ROOT / "robots" / "planar_2link" / "planar_2link.urdf"
    (tmp_path / "arm.urdf").write_text(urdf.read_text())
    path = tmp_path / "cell.toml"
    path.write_text(CELL.format(urdf="arm.urdf"))
    return path


def test_a_hand_written_file_builds_what_the_python_api_builds(tmp_path):
    sc = read_scenario(_cell(tmp_path))
    assert sc.robot == str(tmp_path / "arm.urdf")  # relative to the file
    assert sc.load_robot().ee_frame == "tool"
    other = dataclasses.replace(scenarios.get("panda_wall"), tool_frame="panda_link8")
    assert scenario_from_text(scenario_text(other)).load_robot().ee_frame == "panda_link8"
    python = (
        Wall((-1, 0, 0), ConstantVelocity(-2.6, 0.05, 0.5), name="advancing wall"),
        Sphere(Sinusoid((2.9, 0, 0), (0, 0.2, 0), 2.0), 0.05),
        Box((2.8, 0, 0), (0.05, 0.1, 0.1), np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])),
        Capsule(
            (2.8, 0.5, -0.1),
            (2.8, 0.5, 0.1),
            0.03,
            motion=Ramp((0, 0, 0), (0, -0.1, 0), 0.5, 1.5, smooth=True),
        ),
        Cylinder((2.8, -0.5, 0.0), (0, 0, 2.0), 0.04, 0.1),
        ConvexMesh([[2.9, 0, 0], [3.0, 0, 0], [2.9, 0.1, 0], [2.9, 0, 0.1]]),
    )
    _same_obstacles(sc.walls, python, 3.0)
    assert sc.path.duration == 1.5 and np.array_equal(sc.path.end, [1.2, -0.3, 0.0])
    assert sc.settings.safety_distance == 0.002 and sc.points[0].radius == 0.01
    result = _run(sc, sc.method, 300)  # its first 0.3 s: it runs and commands torques
    assert result.metadata["scenario"] == "my_cell" and np.all(np.isfinite(result.tau))
    assert (
        scenario_from_text(scenario_text(sc)).walls[1].arguments()["center"]
        == sc.walls[1].arguments()["center"]
    )


def _line(path: Path, anchor: str, occurrence: int = 0) -> int:
    """The line (1-based) of the ``occurrence``-th line of ``path`` holding ``anchor``."""
    found = [i for i, text in enumerate(path.read_text().splitlines(), 1) if anchor in text]
    return found[occurrence]


def _broken(tmp_path: Path, old: str, new: str) -> Path:
    path = _cell(tmp_path)
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(
    ("old", "new", "anchor", "says"),
    [
        ("radius = 0.03", "radius = -0.03", "radius = -0.03", "obstacles[3].radius=-0.03 is inv"),
        ("radius = 0.03", "radius = 0.03\ncolour = 3", "colour", "obstacles[3].colour=3"),
        ("period = 2.0", "period = 0.0", "period", "obstacles[1].center.period=0.0"),
        ("amplitude = [0.0, 0.2, 0.0]", "amplitude = [0.2]", "amplitude", "center.amplitude"),
        ('kind = "cylinder"', 'kind = "cone"', "cone", "obstacles[4].kind='cone'"),
        ("half_length = 0.1\n", "", ("[[obstacles]]", 4), "obstacles[4].half_length=None"),
        ("kp = 100.0", 'kp = "stiff"', "kp", "kp='stiff'"),
        ("hold = 0.5", "hold = -1.0", "hold", "hold=-1.0"),
        ("tool_frame", "toolframe", "toolframe", "toolframe="),
        ("safety_distance = 0.002", "safety = 0.002", "safety", "settings.reactive.safety=0.002"),
        ("safety_distance = 0.002", "safety_distance = -1.0", "safety", "reactive.safety_dist"),
        ("duration = 0.5", "duration = -0.5", "duration = -0.5", "path.parts[1].duration=-0.5"),
        ("[[points]]\nframe", "[[points]]\nframes", "frames", "points[0].frames"),
        ('[[points]]\nframe = "tool"', "[[points]]\nframe = 3", "frame = 3", "points[1].frame=3"),
        ("t1 = 1.5", "t1 = 0.1", "t1 = 0.1", "obstacles[3].motion.t1=0.1"),
        ("duration = 1.0", "duration = 1.0 1", "duration = 1.0 1", "not TOML"),
    ],
)
def test_a_bad_file_is_one_line_naming_the_line_and_the_field(tmp_path, old, new, anchor, says):
    path = _broken(tmp_path, old, new)
    line = _line(path, *(anchor if isinstance(anchor, tuple) else (anchor, 0)))
    with pytest.raises(ScenarioFileError) as info:
        read_scenario(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}:{line}: "), message
    assert says in message, message
    assert info.value.line == line


def test_a_bad_file_on_the_command_line_is_exit_code_2(tmp_path, capsys):
    path = _broken(tmp_path, "radius = 0.03", "radius = -3")
    assert main(["run", str(path), "--no-plot"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{path}:{_line(path, 'radius = -3')}: obstacles[3].rad" in err
    assert main(["run", str(tmp_path / "missing.toml")]) == 2
    assert "cannot read it" in capsys.readouterr().err


def test_a_function_of_time_cannot_be_written_and_says_which_field():
    sc = scenarios.get("moving_wall")
    lam = dataclasses.replace(sc, walls=(Wall((1, 0, 0), lambda t: 0.3 + 0.01 * t),))
    with pytest.raises(FieldError, match=r"^obstacles\[0\]\.offset=.*a Python function"):
        scenario_data(lam)
    rate = dataclasses.replace(
        sc, walls=(Wall((1, 0, 0), Ramp(0.2, 0.3, 0.0, 1.0), rate=lambda t: 0.1),)
    )
    with pytest.raises(FieldError, match=r"^obstacles\[0\]\.rate="):
        scenario_data(rate)


def test_resolve_takes_a_scenario_a_name_or_a_file(tmp_path):
    sc = scenarios.get("fig4_8")
    assert resolve_scenario(sc) is sc and resolve_scenario("fig4_8") is sc
    path = write_scenario(sc, tmp_path / "x.toml")
    assert resolve_scenario(path).name == "fig4_8" == resolve_scenario(str(path)).name
    with pytest.raises(scenarios.UnknownScenario):
        resolve_scenario("fig4_99")
    with pytest.raises(robots.InvalidParameter, match="scenario=3"):
        resolve_scenario(3)


# ---------------------------------------------------------------- the motions


@pytest.mark.parametrize(
    "motion",
    [
        Ramp(0.25, 0.35, 2.0, 3.0, smooth=True),
        Ramp((0.0, 0.6, 0.0), (0.0, 0.3, 0.2), 1.2, 1.8),
        ConstantVelocity((1.0, 2.0, 3.0), (0.5, -0.5, 0.1), 0.7),
        ConstantVelocity(-0.2, 0.3),
        Sinusoid((0.0, 0.0, 1.0), (0.1, 0.0, 0.3), 1.7, 0.4),
        Sinusoid(0.5, 0.05, 0.9),
    ],
)
def test_a_motion_rate_is_the_derivative_of_its_value(motion):
    h = 1e-6
    for t in np.linspace(-0.3, 3.3, 37):
        fd = (np.asarray(motion(t + h)) - np.asarray(motion(t - h))) / (2.0 * h)
        if (
            isinstance(motion, (Ramp, ConstantVelocity))
            and min(abs(t - k) for k in (motion.t0, getattr(motion, "t1", motion.t0))) < 2 * h
        ):
            continue  # a kink of the linear ramp
        assert np.allclose(motion.rate(t), fd, atol=1e-6), t
    assert type(motion)(**motion.arguments()) == motion


def test_a_ramp_holds_its_ends_and_an_obstacle_takes_its_exact_rate():
    ramp = Ramp(0.25, 0.35, 2.0, 3.0, smooth=True)
    assert ramp(1.0) == 0.25 and ramp(2.0) == 0.25 and ramp(3.5) == 0.35
    assert ramp.rate(2.5) == pytest.approx(0.15) and ramp.rate(3.5) == 0.0
    wall = Wall((1, 0, 0), ramp)
    assert wall.rate_at(2.3) == ramp.rate(2.3)  # not central differences
    solid = Box((0, 0, 0), (1, 1, 1), motion=Ramp((0, 0, 0), (1, 0, 0), 0.0, 1.0))
    assert np.array_equal(solid.velocity_at(0.5), [1.0, 0.0, 0.0])
    with pytest.raises(robots.InvalidParameter, match="t1"):
        Ramp(0.0, 1.0, 1.0, 1.0)
    with pytest.raises(robots.InvalidParameter, match="amplitude"):
        Sinusoid((0, 0, 0), 0.1, 1.0)


# ---------------------------------------------------------------- TOML text

_FLOATS = st.floats(allow_nan=False, width=64)
_LEAF = st.one_of(_FLOATS, st.integers(-(2**62), 2**62), st.booleans(), st.text(max_size=12))
_VALUES = st.one_of(
    _LEAF,
    st.lists(_FLOATS, max_size=4),
    st.lists(st.lists(_FLOATS, min_size=1, max_size=3), min_size=1, max_size=3),
)
_KEYS = st.text("abcdefgh_-XYZ 0.é", min_size=1, max_size=6)


@settings(max_examples=examples(80), deadline=None)
@given(
    st.dictionaries(
        _KEYS, st.one_of(_VALUES, st.dictionaries(_KEYS, _VALUES, max_size=3)), max_size=5
    )
)
def test_dumps_writes_what_tomllib_reads_back_exactly(data):
    assert tomllib.loads(dumps(data, "a header\nof two lines")) == data


def test_key_lines_knows_tables_arrays_of_tables_and_dotted_keys():
    text = "a = 1\n[t]\nb = 2\n[[arr]]\nc = 3\n[arr.sub]\nd = 4\n[[arr]]\nc = 5\nx.y = 6\n"
    lines = key_lines(text)
    assert lines[("a",)] == 1 and lines[("t", "b")] == 3
    assert lines[("arr", 0, "c")] == 5 and lines[("arr", 0, "sub", "d")] == 7
    assert lines[("arr", 1, "c")] == 9 and lines[("arr", 1, "x", "y")] == 10
    assert lines[("arr", 1)] == 8


def _toml_blocks() -> list[str]:
    text = (ROOT / "docs" / "guides" / "scenario-files.md").read_text()
    return re.findall(r"^```toml\n(.*?)^```", text, re.S | re.M)


@pytest.mark.parametrize("block", _toml_blocks())
def test_the_guide_s_files_read_and_run_clear(block, tmp_path):
    path = tmp_path / "cell.toml"
    path.write_text(block)
    sc = read_scenario(path)
    result = run(sc)
    assert result.metrics["max_penetration"] == 0.0
    assert result.metrics["solver_failures"] == 0
