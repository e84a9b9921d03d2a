"""Scenario variants: what a sweep changes in a scenario, as a flat dict of named numbers.

A variant is ``{parameter: value}``. :func:`apply_variant` turns a scenario and a variant into
the scenario to run and the keyword arguments of :func:`controllers.run`; :func:`grid_variants`
expands a grid (every combination, the last parameter fastest); :func:`random_variants` draws
seeded random layouts of a thesis arm's scenario. Every value a variant holds is explicit, so a
row of a sweep's table alone reproduces its run.

Parameters (:func:`parameter_names` lists them for a scenario):

- run: ``method``, ``kp`` (1/s^2), ``kv`` (1/s), ``dt`` (s), ``integrator``, ``saturate``,
  ``margin`` (m, global planner), ``update_step`` (s, thesis law);
- scenario: ``hold`` (s); the first wall's ``wall_offset`` (m) and its unit normal
  ``wall_nx``, ``wall_ny``, ``wall_nz`` (or ``wall_angle``, rad: its normal turned about the
  world z axis); the path's centre ``centre_x``, ``centre_y``, ``centre_z`` (m: the path is
  translated so that :func:`avoidance.paths.path_centre` lands there); the start configuration
  ``q0_1`` ... ``q0_n`` (rad);
- controller tuning: any field of the method's settings type (:mod:`.methods`:
  :class:`~controllers.LocalSettings` for ``"local"``, :class:`~controllers.SingleStepSettings`
  for ``"single-step"``, :class:`~avoidance.OptimizeSettings` for ``"global-optimize"``; a renamed
  field's old name too), e.g. ``safety_distance`` (m),
  ``horizon``.

Random layouts (:func:`random_variants`, SI units): the path centre moves uniformly within a box
of half-width a quarter of the arm's reach around the scenario's, in the arm's plane for the
planar arm, and is kept only if every point of the path is reachable with a margin of a tenth of
the reach (the closed-form IK on the scenario's branch); the wall's normal turns by up to 30 deg
about the vertical (and tilts by up to 15 deg for the spatial arm); the wall then cuts between 5 %
and 50 % of the path's extent along its normal; the start configuration is the scenario's plus up
to 0.25 rad per joint, kept only if every checked point starts at least 1 cm clear. Variant ``i``
of seed ``s`` is drawn from ``numpy.random.default_rng([s, i])``: the same whatever the number of
variants asked.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from avoidance.geometry import Wall, tool_point
from avoidance.joint_reference import default_branch
from avoidance.paths import Shifted, path_centre
from avoidance.points import PointSet, obstacle_distances
from controllers.experiments.methods import METHODS, canonical_method
from controllers.experiments.methods import method as registered
from controllers.scenarios import Scenario
from robots.errors import ArmguardError, InvalidParameter
from robots.robot import Robot

__all__ = [
    "RANDOM_LIMITS",
    "RUN_PARAMETERS",
    "SCENARIO_PARAMETERS",
    "UNITS",
    "apply_variant",
    "grid_values",
    "grid_variants",
    "parameter_names",
    "random_variants",
]

#: Parameters passed to :func:`controllers.run` as they are.
RUN_PARAMETERS = ("method", "kp", "kv", "dt", "integrator", "saturate", "margin", "update_step")
#: Parameters that change the scenario (``q0_<i>`` for joint i, 1-based, besides these).
SCENARIO_PARAMETERS = (
    "hold",
    "wall_offset",
    "wall_nx",
    "wall_ny",
    "wall_nz",
    "wall_angle",
    "centre_x",
    "centre_y",
    "centre_z",
)
#: The random layouts' ranges: centre box (fraction of the reach), reach margin (fraction),
#: wall turn and tilt (rad), wall cut (fraction of the path's extent), start spread (rad),
#: start clearance (m), draws before giving up.
RANDOM_LIMITS = {
    "centre_box": 0.25,
    "reach_margin": 0.1,
    "wall_turn": math.radians(30.0),
    "wall_tilt": math.radians(15.0),
    "cut": (0.05, 0.5),
    "start_spread": 0.25,
    "start_clearance": 0.01,
    "draws": 1000,
}
#: SI units of the numeric parameters (for tables and figures).
UNITS = {
    "kp": "1/s^2",
    "kv": "1/s",
    "dt": "s",
    "margin": "m",
    "update_step": "s",
    "hold": "s",
    "wall_offset": "m",
    "wall_angle": "rad",
    "centre_x": "m",
    "centre_y": "m",
    "centre_z": "m",
    "safety_distance": "m",
    "activation_distance": "m",
    "influence_distance": "m",
    "horizon_step": "s",
    "braking_time": "s",
    "braking_deceleration": "m/s^2",
}
_SETTINGS = {m: registered(m).settings for m in METHODS if registered(m).settings is not None}


def _field_names(cls: type) -> set[str]:
    """A settings class's fields, and the old names it still takes."""
    return {f.name for f in dataclasses.fields(cls)} | set(getattr(cls, "ALIASES", {}))


_TUNING = tuple(sorted(set().union(*(_field_names(cls) for cls in _SETTINGS.values()))))


def _joint(name: str) -> int | None:
    """The 1-based joint of a ``q0_<i>`` parameter, else None."""
    m = re.fullmatch(r"q0_([1-9][0-9]*)", name)
    return int(m.group(1)) if m else None


def parameter_names(scenario: Scenario, robot: Robot | None = None) -> list[str]:
    """Every parameter a variant of ``scenario`` may set."""
    robot = robot or scenario.load_robot()
    return [
        *RUN_PARAMETERS,
        *SCENARIO_PARAMETERS,
        *(f"q0_{i + 1}" for i in range(robot.nq)),
        *_TUNING,
    ]


def _check_names(names: Sequence[str], scenario: Scenario, field: str) -> Robot | None:
    """Raise for a name that is not a parameter; the robot, if a ``q0_<i>`` made it needed.

    The robot (a URDF to parse: half a second for the Panda) is loaded only to check joint
    indices, so a variant without ``q0_<i>`` does not load it twice.
    """
    static = {*RUN_PARAMETERS, *SCENARIO_PARAMETERS, *_TUNING}
    robot = None
    for name in names:
        if name in static:
            continue
        if _joint(name) is not None:
            robot = robot or scenario.load_robot()
            if _joint(name) <= robot.nq:
                continue
        raise InvalidParameter(field, name, "one of " + ", ".join(parameter_names(scenario, robot)))
    return robot


def grid_values(grid: Mapping[str, Any]) -> dict[str, list]:
    """``grid`` with every value a list (a lone value becomes a list of one).

    Raises:
        InvalidParameter: ``grid`` is not a mapping, or a parameter has no values.
    """
    if not isinstance(grid, Mapping):
        raise InvalidParameter("grid", grid, "a mapping of parameter name to a list of values")
    out = {}
    for name, v in grid.items():
        values = [v] if isinstance(v, str | int | float | bool) else list(v)
        if not values:
            raise InvalidParameter(f"grid[{name!r}]", v, "at least one value")
        out[name] = values
    return out


def grid_variants(
    grid: Mapping[str, Sequence[Any]], scenario: Scenario | None = None
) -> list[dict[str, Any]]:
    """Every combination of ``grid``'s values, the last parameter varying fastest.

    Args:
        grid: Parameter name to its values (a non-empty sequence each).
        scenario: When given, the names are checked against :func:`parameter_names`.

    Raises:
        InvalidParameter: an unknown name, or a parameter without values.
    """
    values = grid_values(grid)
    names = list(values)
    if scenario is not None:
        _check_names(names, scenario, "grid")
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*values.values())]


def apply_variant(
    scenario: Scenario, variant: Mapping[str, Any]
) -> tuple[Scenario, dict[str, Any]]:
    """The scenario a variant runs and the keyword arguments of :func:`controllers.run`.

    Keys that are not parameters (a sweep's bookkeeping columns ``variant``, ``seed``) are
    ignored only when they start with an underscore or are ``variant``/``seed``.

    Raises:
        InvalidParameter: an unknown parameter, a wall parameter on a scenario whose first
            obstacle is not a static wall, ``wall_angle`` with ``wall_n*``, a tuning field the
            method has no setting for, or a bad value (named by the check that refuses it).
    """
    params = {
        k: v for k, v in variant.items() if k not in ("variant", "seed") and not k.startswith("_")
    }
    robot = _check_names(list(params), scenario, "variant")
    kwargs = {k: params[k] for k in RUN_PARAMETERS if k in params}
    if "saturate" in kwargs:
        kwargs["saturate"] = _boolean("saturate", kwargs["saturate"])
    changes: dict[str, Any] = {}
    if "hold" in params:
        changes["hold"] = params["hold"]
    if any(k.startswith("wall_") for k in params):
        changes["walls"] = _moved_wall(scenario, params)
    if any(k.startswith("centre_") for k in params):
        here = path_centre(scenario.path)
        target = here.copy()
        for axis, key in enumerate(("centre_x", "centre_y", "centre_z")):
            if key in params:
                target[axis] = _number(key, params[key])
        changes["path"] = Shifted(scenario.path, target - here)
    joints = {_joint(k): v for k, v in params.items() if _joint(k)}
    if joints:
        q0 = np.array(scenario.q0 if scenario.q0 is not None else robot.q0, dtype=float)
        for i, value in joints.items():
            q0[i - 1] = _number(f"q0_{i}", value)
        changes["q0"] = tuple(float(x) for x in q0)
    tuning = {k: v for k, v in params.items() if k in _TUNING}
    if tuning:
        kwargs["settings"] = _tuned(scenario, kwargs.get("method") or scenario.method, tuning)
    return (dataclasses.replace(scenario, **changes) if changes else scenario), kwargs


def _tuned(scenario: Scenario, method: str, tuning: Mapping[str, Any]) -> Any:
    """The method's settings (the scenario's, or its defaults) with the ``tuning`` fields."""
    cls = _SETTINGS.get(canonical_method(method))
    if cls is None:
        valid = " or ".join(repr(m) for m in _SETTINGS)
        raise InvalidParameter("method", method, f"{valid} for the tuning fields {sorted(tuning)}")
    aliases = getattr(cls, "ALIASES", {})
    known = {f.name: f for f in dataclasses.fields(cls)}
    typed = {}
    for name, value in tuning.items():
        field = known.get(aliases.get(name, name))
        if field is None:
            valid = f"a field of {cls.__name__} for method {method!r}: " + ", ".join(known)
            raise InvalidParameter("variant", name, valid)
        typed[field.name] = _typed(name, value, field)
    return dataclasses.replace(scenario.settings_for(cls) or cls(), **typed)


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InvalidParameter(name, value, "a number")
    return float(value)


def _boolean(name: str, value: Any) -> bool:
    if isinstance(value, bool | np.bool_):
        return bool(value)
    raise InvalidParameter(name, value, "true or false")


def _typed(name: str, value: Any, f: dataclasses.Field) -> Any:
    """A grid value as the settings field wants it (an integral float for an int field)."""
    default = f.default
    if isinstance(default, bool):
        return _boolean(name, value)
    if isinstance(default, int) and isinstance(value, float) and value.is_integer():
        return int(value)
    return value


def _moved_wall(scenario: Scenario, params: Mapping[str, Any]) -> tuple:
    wall = _first_wall(scenario, "variant", sorted(k for k in params if k.startswith("wall_")))
    walls = list(scenario.walls)
    normal = wall.normal.copy()
    given = [k for k in ("wall_nx", "wall_ny", "wall_nz") if k in params]
    if given and "wall_angle" in params:
        raise InvalidParameter("variant", "wall_angle", "either wall_angle or wall_n*, not both")
    for axis, key in enumerate(("wall_nx", "wall_ny", "wall_nz")):
        if key in params:
            normal[axis] = _number(key, params[key])
    if "wall_angle" in params:
        normal = _turned(normal, _number("wall_angle", params["wall_angle"]))
    length = float(np.linalg.norm(normal))
    if given and abs(length - 1.0) > 1e-9:
        raise InvalidParameter(
            "wall_n", normal.tolist(), "a unit normal (wall_nx, wall_ny, wall_nz)"
        )
    offset = (
        _number("wall_offset", params["wall_offset"]) if "wall_offset" in params else wall.offset
    )
    walls[0] = Wall(normal, offset, name=f"{wall.name} (variant)")
    return tuple(walls)


def _first_wall(scenario: Scenario, field: str, value: Any) -> Wall:
    """The scenario's first obstacle, which must be a static wall (else ``field`` is refused)."""
    walls = scenario.walls
    if not walls or not isinstance(walls[0], Wall) or walls[0].moving:
        raise InvalidParameter(field, value, "a scenario whose first obstacle is a static wall")
    return walls[0]


def _turned(normal: np.ndarray, angle: float) -> np.ndarray:
    """``normal`` turned by ``angle`` (rad) about the world z axis."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * normal[0] - s * normal[1], s * normal[0] + c * normal[1], normal[2]])


# ----------------------------------------------------------------------------- random layouts
def _reach(robot: Robot) -> tuple[np.ndarray, float, float, bool]:
    """(shoulder (m), smallest and largest reach (m), planar) of a thesis arm."""
    a = robot.analytic
    if a.n == 2:
        return np.zeros(3), abs(a.l1 - a.l2), a.l1 + a.l2, True
    return np.array([0.0, 0.0, a.l1]), abs(a.l2 - a.l3), a.l2 + a.l3, False


def random_variants(
    scenario: Scenario, count: int, seed: int = 0, *, start: int = 0
) -> list[dict[str, Any]]:
    """``count`` random layouts of ``scenario`` (see the module docstring), seeded.

    Args:
        scenario: A scenario of a thesis arm (closed-form IK) whose first obstacle is a static
            wall.
        count: Number of variants (>= 0).
        seed: The sweep's seed; variant ``i`` uses ``default_rng([seed, i])``.
        start: Index of the first variant (to extend a sweep).

    Returns:
        One dict per variant: ``wall_offset``, ``wall_nx/ny/nz``, ``centre_x/y/z``, ``q0_i``.

    Raises:
        InvalidParameter: a robot without a closed-form IK, no static first wall, a bad count
            or seed, or no valid layout within :data:`RANDOM_LIMITS` draws.
    """
    if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 0:
        raise InvalidParameter("random", count, "a number of variants >= 0")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InvalidParameter("seed", seed, "an integer >= 0")
    robot = scenario.load_robot()
    if robot.analytic is None:
        raise InvalidParameter(
            "random",
            count,
            "random layouts of a thesis arm's scenario "
            "(planar_2link, crs_3dof: closed-form reachability)",
        )
    _first_wall(scenario, "random", count)
    layout = _Layout(robot, scenario)
    return [
        layout.draw(np.random.default_rng([int(seed), int(i)])) for i in range(start, start + count)
    ]


class _Layout:
    """Draws and checks random layouts of one scenario."""

    def __init__(self, robot: Robot, scenario: Scenario) -> None:
        self.robot, self.scenario = robot, scenario
        self.shoulder, self.r_min, self.r_max, self.planar = _reach(robot)
        self.branch = scenario.branch or default_branch(robot)
        self.times = np.linspace(0.0, scenario.path.duration, 97)
        self.samples = scenario.path.sample_many(self.times)[0]
        self.centre = path_centre(scenario.path)
        self.normal = scenario.walls[0].normal.copy()
        self.q0 = np.array(scenario.q0 if scenario.q0 is not None else robot.q0, dtype=float)
        self.points = PointSet(robot, scenario.points or [tool_point(robot)])

    def reachable(self, samples: np.ndarray) -> bool:
        margin = RANDOM_LIMITS["reach_margin"] * self.r_max
        rel = samples - self.shoulder
        r = np.linalg.norm(rel, axis=1)
        if np.any(r > self.r_max - margin) or np.any(r < self.r_min + margin):
            return False
        if not self.planar and np.any(np.hypot(rel[:, 0], rel[:, 1]) < margin):
            return False  # the waist axis, where the spatial arm's IK is singular
        try:
            for p in samples:
                self.robot.analytic.ik_branch(p, self.branch)
        except ArmguardError:
            return False
        return True

    def draw(self, rng: np.random.Generator) -> dict[str, Any]:
        lim = RANDOM_LIMITS
        box = lim["centre_box"] * self.r_max
        for _ in range(lim["draws"]):
            shift = rng.uniform(-box, box, 3)
            if self.planar:
                shift[2] = 0.0
            samples = self.samples + shift
            if not self.reachable(samples):
                continue
            n = _turned(self.normal, rng.uniform(-lim["wall_turn"], lim["wall_turn"]))
            if not self.planar:
                tilt = rng.uniform(-lim["wall_tilt"], lim["wall_tilt"])
                side = np.cross([0.0, 0.0, 1.0], n)
                if np.linalg.norm(side) > 1e-9:  # Rodrigues about the horizontal axis z x n
                    k = side / np.linalg.norm(side)
                    n = (
                        n * math.cos(tilt)
                        + np.cross(k, n) * math.sin(tilt)
                        + k * (k @ n) * (1.0 - math.cos(tilt))
                    )
            n /= np.linalg.norm(n)
            along = samples @ n
            cut = rng.uniform(*lim["cut"])
            offset = float(along.min() + cut * (along.max() - along.min()))
            q0 = self.q0 + rng.uniform(-lim["start_spread"], lim["start_spread"], self.q0.size)
            if not self._clear(q0, Wall(n, offset)):
                continue
            centre = self.centre + shift
            out: dict[str, Any] = {
                "wall_offset": offset,
                "wall_nx": float(n[0]),
                "wall_ny": float(n[1]),
                "wall_nz": float(n[2]),
                "centre_x": float(centre[0]),
                "centre_y": float(centre[1]),
                "centre_z": float(centre[2]),
            }
            out.update({f"q0_{i + 1}": float(x) for i, x in enumerate(q0)})
            return out
        raise InvalidParameter(
            "random",
            self.scenario.name,
            f"a scenario with valid random layouts (none in {lim['draws']} draws)",
        )

    def _clear(self, q0: np.ndarray, wall: Wall) -> bool:
        walls = (wall, *self.scenario.walls[1:])
        d = obstacle_distances(self.points.positions_at(q0), self.points.radii, walls)
        return bool(d.min() >= RANDOM_LIMITS["start_clearance"])
