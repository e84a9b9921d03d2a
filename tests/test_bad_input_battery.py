"""The bad-input battery: every public entry point, one case per test, a clear ArmguardError.

Each case names the field it expects in the message; never a NaN result, never a hang, never a
traceback from inside numpy or Pinocchio. The command-line cases expect exit code 2 and one
line on stderr. An int gain must work where a float does; a string must not.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import robots
from avoidance import Circle, Point, Sphere, Wall
from avoidance.paths import Hold
from controllers import (
    ComputedTorque,
    LocalAvoidance,
    Playback,
    SingleStepAvoidance,
    SingleStepSettings,
    run,
    simulate,
)
from controllers.scenarios.registry import UnknownScenario
from controllers.simulation import SimulationDiverged
from robots.errors import (
    ArmguardError,
    InvalidParameter,
    ModelError,
    SingularTargetError,
    UnknownFrame,
    UnknownRobot,
    UnreachableError,
)

NAN, INF = float("nan"), float("inf")


def _planar():
    return robots.load("planar_2link")


def _wall():
    return Wall((1, 0, 0), 0.3)


def _local(**kw):
    args = {"obstacles": [_wall()], "kp": 95.0, **kw}
    return LocalAvoidance(_planar(), **args)


def _single_step(**kw):
    args = {"obstacles": [_wall()], "kp": 95.0, **kw}
    return SingleStepAvoidance(_planar(), **args)


def _urdf(tmp: Path, text: str) -> Path:
    path = tmp / "bad.urdf"
    path.write_text(text)
    return path


NO_JOINTS = '<robot name="rock"><link name="base"/></robot>'

# (label, call, error type, a word the message must contain)
CASES = [
    # robots
    ("unknown robot", lambda tmp: robots.load("ur99"), UnknownRobot, "ur99"),
    ("missing URDF", lambda tmp: robots.load(tmp / "nope.urdf"), ModelError, "nope.urdf"),
    ("URDF not XML", lambda tmp: robots.load(_urdf(tmp, "not xml <<")), ModelError, "bad.urdf"),
    ("URDF without joints", lambda tmp: robots.load(_urdf(tmp, NO_JOINTS)), ModelError, "joint"),
    (
        "unknown tool frame",
        lambda tmp: robots.load("planar_2link", ee_frame="hand"),
        UnknownFrame,
        "hand",
    ),
    ("q with NaN", lambda tmp: _planar().ee_position([NAN, 0.0]), InvalidParameter, "q"),
    ("q with inf", lambda tmp: _planar().gravity([INF, 0.0]), InvalidParameter, "q"),
    (
        "q of the wrong shape",
        lambda tmp: _planar().mass_matrix([0.0, 0.0, 0.0]),
        InvalidParameter,
        "q",
    ),
    ("q as a string", lambda tmp: _planar().ee_position("0 0"), InvalidParameter, "q"),
    (
        "v with NaN",
        lambda tmp: _planar().nonlinear_effects([0, 0], [NAN, 0]),
        InvalidParameter,
        "v",
    ),
    (
        "unreachable IK target",
        lambda tmp: robots.analytic.planar_2link.ik([3.0, 0.0]),
        UnreachableError,
        "reach",
    ),
    (
        "singular IK target",
        lambda tmp: robots.analytic.crs_3dof.ik([0.0, 0.0, 0.3]),
        SingularTargetError,
        "undetermined",
    ),
    # obstacles and points
    ("zero wall normal", lambda tmp: Wall((0, 0, 0), 0.3), InvalidParameter, "normal"),
    ("NaN wall offset", lambda tmp: Wall((1, 0, 0), NAN), InvalidParameter, "offset"),
    ("NaN in a wall normal", lambda tmp: Wall((NAN, 0, 0), 0.3), InvalidParameter, "normal"),
    ("negative sphere radius", lambda tmp: Sphere((0, 0, 0), -0.1), InvalidParameter, "radius"),
    ("zero sphere radius", lambda tmp: Sphere((0, 0, 0), 0.0), InvalidParameter, "radius"),
    ("inf sphere centre", lambda tmp: Sphere((INF, 0, 0), 0.1), InvalidParameter, "center"),
    ("negative point radius", lambda tmp: Point("tool", radius=-1.0), InvalidParameter, "radius"),
    (
        "point on an unknown frame",
        lambda tmp: _local(points=[Point("elbow_of_the_moon")]),
        UnknownFrame,
        "elbow_of_the_moon",
    ),
    # controllers: construction
    ("string gain", lambda tmp: _local(kp="95"), InvalidParameter, "kp"),
    ("negative gain", lambda tmp: _single_step(kp=-1.0), InvalidParameter, "kp"),
    ("zero gain", lambda tmp: _local(kp=0.0), InvalidParameter, "kp"),
    ("NaN gain", lambda tmp: _single_step(kv=NAN), InvalidParameter, "kv"),
    ("dt <= 0", lambda tmp: _local(dt=0.0), InvalidParameter, "dt"),
    ("dt beyond 0.1 s", lambda tmp: _single_step(dt=0.5), InvalidParameter, "dt"),
    (
        "torque limit of the wrong shape",
        lambda tmp: _local(torque_limit=[1.0, 2.0, 3.0]),
        InvalidParameter,
        "torque_limit",
    ),
    (
        "negative torque limit",
        lambda tmp: _single_step(torque_limit=-5.0),
        InvalidParameter,
        "torque_limit",
    ),
    (
        "an obstacle that is not one",
        lambda tmp: _single_step(obstacles=[(1, 0, 0)]),
        InvalidParameter,
        "obstacles[0]",
    ),
    ("task axes out of range", lambda tmp: _local(task_axes=(0, 3)), InvalidParameter, "task_axes"),
    ("bad settings type", lambda tmp: _single_step(settings="fast"), InvalidParameter, "settings"),
    (
        "NaN in the settings",
        lambda tmp: SingleStepSettings(barrier_gains=(NAN, 1.0)),
        InvalidParameter,
        "barrier_gains",
    ),
    (
        "computed torque string gain",
        lambda tmp: ComputedTorque(_planar(), kp="x"),
        InvalidParameter,
        "kp",
    ),
    # controllers: the tick
    (
        "NaN q in a tick",
        lambda tmp: _local().torque([NAN, 1.0], [0, 0], [1, 0, 0]),
        InvalidParameter,
        "q",
    ),
    (
        "inf v in a tick",
        lambda tmp: _single_step().torque([0.1, 1.0], [INF, 0], [1, 0, 0]),
        InvalidParameter,
        "v",
    ),
    (
        "NaN reference",
        lambda tmp: _single_step().torque([0.1, 1.0], [0, 0], [NAN, 0, 0]),
        InvalidParameter,
        "x_ref",
    ),
    (
        "reference of the wrong shape",
        lambda tmp: _local().torque([0.1, 1.0], [0, 0], [1, 0]),
        InvalidParameter,
        "x_ref",
    ),
    (
        "no reference at all",
        lambda tmp: _single_step().torque([0.1, 1.0], [0, 0]),
        InvalidParameter,
        "x_ref",
    ),
    (
        "NaN time",
        lambda tmp: _local().torque([0.1, 1.0], [0, 0], [1, 0, 0], t=NAN),
        InvalidParameter,
        "t",
    ),
    # simulation and runs
    (
        "zero duration",
        lambda tmp: simulate(_planar(), lambda t, q, v: np.zeros(2), duration=0.0),
        InvalidParameter,
        "duration",
    ),
    (
        "negative dt",
        lambda tmp: simulate(_planar(), lambda t, q, v: np.zeros(2), duration=1.0, dt=-1e-3),
        InvalidParameter,
        "dt",
    ),
    (
        "unknown integrator",
        lambda tmp: simulate(
            _planar(), lambda t, q, v: np.zeros(2), duration=0.1, integrator="leapfrog"
        ),
        InvalidParameter,
        "integrator",
    ),
    (
        "a policy returning NaN",
        lambda tmp: simulate(_planar(), lambda t, q, v: np.full(2, NAN), duration=0.1),
        SimulationDiverged,
        "torque",
    ),
    ("unknown scenario", lambda tmp: run("fig9_9"), UnknownScenario, "fig9_9"),
    ("unknown method", lambda tmp: run("fig4_5", "magic"), InvalidParameter, "method"),
    (
        "global method with a sphere",
        lambda tmp: run("sphere_obstacle", "global-clip"),
        InvalidParameter,
        "method",
    ),
    (
        "bad playback rate",
        lambda tmp: Playback(
            simulate(_planar(), lambda t, q, v: np.zeros(2), duration=0.05), robot=_planar(), fps=0
        ),
        InvalidParameter,
        "fps",
    ),
    ("bad path radius", lambda tmp: Circle((0, 0, 0), -0.1, 1.0), InvalidParameter, "radius"),
    ("bad hold duration", lambda tmp: Hold((0, 0, 0), -1.0), InvalidParameter, "duration"),
]


@pytest.mark.parametrize(("label", "call", "error", "word"), CASES, ids=[c[0] for c in CASES])
def test_bad_input_gives_a_clear_error(tmp_path, label, call, error, word):
    """The concrete class, from the one root; an InvalidParameter blames the field itself
    (``name``: every such message says "invalid" and "expected", so a word of it proves
    nothing); the others name what is wrong."""
    with pytest.raises(error) as err:
        call(tmp_path)
    assert type(err.value) is error and isinstance(err.value, ArmguardError)
    message = str(err.value)
    if isinstance(err.value, InvalidParameter):
        assert err.value.name == word, message
        assert message.startswith(f"{word}="), message
    else:
        assert word.lower() in message.lower(), message
    assert "Traceback" not in message


def test_the_battery_has_at_least_40_cases():
    assert len(CASES) + len(CLI_CASES) >= 40


def test_an_int_gain_works_where_a_float_does():
    a, b = _single_step(kp=95), _single_step(kp=95.0)
    x = [1.2, 0.4, 0.0]
    np.testing.assert_array_equal(a.torque([0.1, 1.0], [0, 0], x), b.torque([0.1, 1.0], [0, 0], x))


#: (command line, what its one error line must blame)
CLI_CASES = [
    (("run", "fig9_9"), "unknown scenario 'fig9_9'"),
    (("run", "fig4_5", "--method", "magic"), "argument --method: invalid choice: 'magic'"),
    (("run", "fig4_5", "--kp", "-3"), "kp=-3.0 is invalid"),
    (("run", "fig4_5", "--kp", "nan"), "kp=nan is invalid"),
    (("run", "fig4_5", "--dt", "0"), "dt=0.0 is invalid"),
    (("run", "fig4_5", "--dt", "abc"), "argument --dt: invalid float value: 'abc'"),
    (("run", "fig4_5", "--loop"), "--loop=True is invalid"),
    (("run", "fig4_5", "--fps", "0", "--html"), "--fps=0.0 is invalid"),
    (("run", "fig4_5", "--plant", "heavy"), "argument --plant: invalid choice: 'heavy'"),
    (("compare", "fig9_9"), "unknown scenario 'fig9_9'"),
    (("check", "--states", "0"), "--states=0 is invalid"),
    (("frobnicate",), "argument command: invalid choice: 'frobnicate'"),
]


@pytest.mark.parametrize(("args", "blamed"), CLI_CASES, ids=[" ".join(a) for a, _ in CLI_CASES])
def test_bad_command_lines_are_one_line_and_exit_code_2(tmp_path, args, blamed):
    exe = Path(sys.executable).with_name("armguard")
    proc = subprocess.run(
        [str(exe), *args, *(["--out", str(tmp_path)] if args[0] in ("run", "compare") else [])],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"armguard: error: {blamed}"), proc.stderr
