"""A scenario as plain data (what a TOML file holds), and back, exactly.

:func:`scenario_data` turns a :class:`~controllers.scenarios.Scenario` into nested dicts and lists
of strings, numbers and booleans; :func:`scenario_from_data` builds the scenario again. Paths,
obstacles and motions are written as their class's ``kind`` and the keyword arguments that
rebuild them (their ``arguments()``), so the scenario read back is the one written, bit for bit.

A bad value raises :class:`FieldError`: the path of the field in the data
(``("obstacles", 1, "radius")``), the value, what is valid. :mod:`.scenario_files` adds the file
and the line.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import pinocchio as pin

from avoidance.geometry import Point, Sphere, Wall
from avoidance.motions import ConstantVelocity, Motion, Ramp, Sinusoid
from avoidance.paths import Circle, Hold, Line, Path, Polygon, Sequence, Shifted
from avoidance.planning import OptimizeSettings
from avoidance.shapes import Box, Capsule, ConvexMesh, Cylinder
from avoidance.terms.orientation import Orientation
from avoidance.turns import Spin, Swing
from controllers.online.settings import LocalSettings, SingleStepSettings
from controllers.scenarios import Scenario
from robots.errors import InvalidParameter
from robots.validate import as_scalar

__all__ = ["MOTIONS", "OBSTACLES", "PATHS", "SETTINGS", "FieldError", "scenario_data"]
__all__ += ["scenario_from_data"]

Where = tuple[str | int, ...]

PATHS: dict[str, type] = {
    "circle": Circle,
    "line": Line,
    "polygon": Polygon,
    "hold": Hold,
    "sequence": Sequence,
    "shifted": Shifted,
}
OBSTACLES: dict[str, type] = {
    "wall": Wall,
    "sphere": Sphere,
    "box": Box,
    "capsule": Capsule,
    "cylinder": Cylinder,
    "convex_mesh": ConvexMesh,
}
MOTIONS: dict[str, type] = {
    "ramp": Ramp,
    "constant_velocity": ConstantVelocity,
    "sinusoid": Sinusoid,
    "spin": Spin,
    "swing": Swing,
}
SETTINGS: dict[str, type] = {
    "local": LocalSettings,
    "single-step": SingleStepSettings,
    "optimize": OptimizeSettings,
}
#: Settings tables renamed in 0.3 (old -> new): a file with the old name still reads.
RENAMED_SETTINGS = {"reactive": "single-step"}
#: An obstacle's rate arguments: written only as its motion's own rate (then left out).
_RATES = {"rate", "velocity", "motion_rate", "turn_rate"}
_TEXT = ("name", "robot", "method", "description", "figure", "plot_unit", "branch", "tool_frame")
_NUMBERS = {
    "kp": dict(low=0.0, low_open=True),
    "kv": dict(low=0.0),
    "hold": dict(low=0.0),
    "dt": dict(low=0.0, high=0.1, low_open=True),
    "update_step": dict(low=0.0, low_open=True),
}
_REQUIRED = ("name", "robot", "path", "kp")


def _where_text(where: Where) -> str:
    text = ""
    for part in where:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


class FieldError(InvalidParameter):
    """A field of a scenario's data that cannot be written or read.

    Attributes:
        where: Its path in the data (``("obstacles", 1, "radius")``).
        name: The same as text (``"obstacles[1].radius"``); ``value``, ``valid`` as
            :class:`~robots.errors.InvalidParameter`.
    """

    def __init__(self, where: Where, value: Any, valid: str) -> None:
        self.where = tuple(where)
        super().__init__(_where_text(self.where), value, valid)


# ---------------------------------------------------------------- writing


def scenario_data(scenario: Scenario) -> dict[str, Any]:
    """``scenario`` as plain data (see the module docstring); raises :class:`FieldError`."""
    if not isinstance(scenario, Scenario):
        raise FieldError((), scenario, "a controllers.scenarios.Scenario")
    data: dict[str, Any] = {}
    for f in dataclasses.fields(Scenario):
        value = getattr(scenario, f.name)
        if value is None:
            continue
        key = "obstacles" if f.name == "walls" else f.name
        data[key] = _WRITERS.get(f.name, _plain)(value, (key,))
    return data


def _plain(value: Any, where: Where) -> Any:
    """Numbers, strings, booleans, arrays of them: as TOML holds them."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    if isinstance(value, str):
        return value
    if isinstance(value, np.ndarray) or isinstance(value, (list, tuple)):
        return [_plain(v, (*where, i)) for i, v in enumerate(value)]
    raise FieldError(where, value, "a number, a string, a boolean or an array of them")


def _kind_of(value: Any, kinds: Mapping[str, type], where: Where, what: str) -> str:
    kind = next((k for k, cls in kinds.items() if type(value) is cls), None)
    if kind is None:
        names = ", ".join(cls.__name__ for cls in kinds.values())
        why = " (a Python function cannot be written to a file)" if callable(value) else ""
        raise FieldError(where, value, f"{what}: one of {names}{why}")
    return kind


def _object(value: Any, kinds: Mapping[str, type], where: Where, what: str) -> dict[str, Any]:
    """``{"kind": ..., **arguments}`` of a path, an obstacle or a motion."""
    out: dict[str, Any] = {"kind": _kind_of(value, kinds, where, what)}
    arguments = value.arguments()
    for key, arg in arguments.items():
        at = (*where, key)
        if arg is None:
            continue
        if key in _RATES and kinds is OBSTACLES:
            motions = [a for a in arguments.values() if isinstance(a, Motion)]
            if not any(getattr(arg, "__self__", None) is m for m in motions):
                raise FieldError(at, arg, "none, or the motion's own rate (a function is not data)")
            continue
        out[key] = _argument(arg, at)
    return out


def _argument(arg: Any, where: Where) -> Any:
    if isinstance(arg, Motion):
        return _object(arg, MOTIONS, where, "a motion of avoidance.motions")
    if isinstance(arg, Path):
        return _object(arg, PATHS, where, "a path of avoidance.paths")
    if isinstance(arg, list) and arg and all(isinstance(a, Path) for a in arg):
        return [_argument(a, (*where, i)) for i, a in enumerate(arg)]
    if callable(arg):
        raise FieldError(where, arg, "data: a motion of avoidance.motions, not a Python function")
    return _plain(arg, where)


def _obstacles(value: Any, where: Where) -> list[dict[str, Any]]:
    return [_object(o, OBSTACLES, (*where, i), "an obstacle") for i, o in enumerate(value)]


def _points(value: Any, where: Where) -> list[dict[str, Any]]:
    out = []
    for i, p in enumerate(value):
        if not isinstance(p, Point):
            raise FieldError((*where, i), p, "an avoidance.Point")
        out.append({"frame": p.frame, "offset": list(p.offset), "radius": p.radius})
    return out


def _orientation(value: Any, where: Where) -> dict[str, Any]:
    if not isinstance(value, Orientation):
        raise FieldError(where, value, "an avoidance.terms.Orientation")
    target = value.target.rotation if isinstance(value.target, pin.SE3) else value.target
    if callable(target):
        raise FieldError((*where, "target"), target, "a fixed rotation (a function is not data)")
    out = {"target": _plain(np.asarray(target, dtype=float), (*where, "target"))}
    out |= {"weights": _plain(value.weights, (*where, "weights"))}
    return out | {"kp": value.kp, "kv": value.kv, "scale": value.scale}


def _settings(value: Any, where: Where) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for i, s in enumerate(value if isinstance(value, tuple) else (value,)):
        kind = _kind_of(s, SETTINGS, (*where, i), "settings")
        fields = [f for f in dataclasses.fields(s) if f.init]
        changed = {f.name: getattr(s, f.name) for f in fields if getattr(s, f.name) != f.default}
        out[kind] = {k: _plain(v, (*where, kind, k)) for k, v in changed.items()}
    return out


_WRITERS: dict[str, Callable[[Any, Where], Any]] = {
    "path": lambda v, w: _object(v, PATHS, w, "a path of avoidance.paths"),
    "walls": _obstacles,
    "points": _points,
    "orientation": _orientation,
    "settings": _settings,
}


# ---------------------------------------------------------------- reading


def scenario_from_data(data: Mapping[str, Any]) -> Scenario:
    """The scenario ``data`` describes (see the module docstring); raises :class:`FieldError`."""
    if not isinstance(data, Mapping):
        raise FieldError((), data, "a table of scenario fields")
    known = {
        ("obstacles" if f.name == "walls" else f.name): f for f in dataclasses.fields(Scenario)
    }
    for key in data:
        if key not in known:
            raise FieldError((key,), data[key], "a scenario field: " + ", ".join(known))
    for key in _REQUIRED:
        if key not in data:
            raise FieldError((key,), None, f"a value: {key} is required")
    kwargs = {
        known[key].name: _READERS.get(key, _read_plain)(value, (key,))
        for key, value in data.items()
    }
    return Scenario(**kwargs)


def _read_plain(value: Any, where: Where) -> Any:
    key = where[-1]
    if key in _TEXT:
        if not isinstance(value, str):
            raise FieldError(where, value, "a string")
        return value
    if key in _NUMBERS:
        return _number(value, where, **_NUMBERS[key])
    if key == "self_collision":
        if not isinstance(value, bool):
            raise FieldError(where, value, "true or false")
        return value
    if key == "tags":
        return tuple(_strings(value, where))
    if key in ("q0", "v0"):
        return tuple(_number(v, (*where, i)) for i, v in enumerate(_array(value, where)))
    if key == "task_axes":
        return _task_axes(value, where)
    if key == "geometry":
        if value in ("collision", "capsules"):
            return value
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise FieldError(where, value, '"collision", "capsules" or an array of geometry names')
        return tuple(value)
    raise FieldError(where, value, "a known field")  # pragma: no cover (every field has a reader)


def _number(value: Any, where: Where, **bounds: Any) -> float:
    if isinstance(value, bool):
        raise FieldError(where, value, "a number")
    try:
        return as_scalar(str(where[-1]), value, **bounds)
    except InvalidParameter as exc:
        raise FieldError(where, value, exc.valid) from None


def _array(value: Any, where: Where) -> list[Any]:
    if not isinstance(value, list):
        raise FieldError(where, value, "an array")
    return value


def _strings(value: Any, where: Where, alternative: str = "") -> list[str]:
    valid = f'"{alternative}" or an array of strings' if alternative else "an array of strings"
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise FieldError(where, value, valid)
    return value


def _task_axes(value: Any, where: Where) -> tuple[int, ...]:
    axes = _array(value, where)
    if not axes or not all(isinstance(a, int) and not isinstance(a, bool) for a in axes):
        raise FieldError(where, value, "an array of world axes 0, 1, 2 (x, y, z)")
    if not all(0 <= a <= 2 for a in axes) or len(set(axes)) != len(axes):
        raise FieldError(where, value, "distinct world axes 0, 1, 2 (x, y, z)")
    return tuple(axes)


def _read_object(value: Any, kinds: Mapping[str, type], where: Where) -> Any:
    """Build a path, an obstacle or a motion from ``{"kind": ..., **arguments}``."""
    if not isinstance(value, Mapping):
        raise FieldError(where, value, "a table with a kind: " + ", ".join(kinds))
    kind = value.get("kind")
    if kind not in kinds:
        raise FieldError((*where, "kind"), kind, "one of " + ", ".join(kinds))
    cls = kinds[kind]
    parameters = inspect.signature(cls).parameters
    allowed = [p for p in parameters if p not in _RATES or kinds is not OBSTACLES]
    needed = [p for p, spec in parameters.items() if spec.default is inspect.Parameter.empty]
    for key in needed:
        if key not in value:
            raise FieldError((*where, key), None, f"a value: a {kind} needs {', '.join(needed)}")
    kwargs = {}
    for key, arg in value.items():
        if key == "kind":
            continue
        if key not in allowed:
            raise FieldError((*where, key), arg, f"an argument of a {kind}: " + ", ".join(allowed))
        kwargs[key] = _read_argument(arg, (*where, key))
    try:
        return cls(**kwargs)
    except InvalidParameter as exc:
        key = exc.name.split("[")[0].split("(")[0]
        raise FieldError((*where, key), exc.value, exc.valid) from None


def _read_argument(arg: Any, where: Where) -> Any:
    """An argument as read: a table is a motion (or a path, in a shifted path)."""
    if isinstance(arg, Mapping):
        return _read_object(arg, PATHS if arg.get("kind") in PATHS else MOTIONS, where)
    if isinstance(arg, list) and arg and all(isinstance(a, Mapping) for a in arg):
        return [_read_object(a, PATHS, (*where, i)) for i, a in enumerate(arg)]
    return arg


def _read_obstacles(value: Any, where: Where) -> tuple[Any, ...]:
    items = _array(value, where)
    return tuple(_read_object(o, OBSTACLES, (*where, i)) for i, o in enumerate(items))


def _read_points(value: Any, where: Where) -> tuple[Point, ...]:
    out = []
    for i, p in enumerate(_array(value, where)):
        if not isinstance(p, Mapping):
            raise FieldError((*where, i), p, "a table with a frame (a frame name), offset, radius")
        extra = sorted(set(p) - {"frame", "offset", "radius"})
        if extra:
            raise FieldError((*where, i, extra[0]), p[extra[0]], "frame, offset, radius")
        if not isinstance(p.get("frame"), str):
            raise FieldError((*where, i, "frame"), p.get("frame"), "a frame name (a string)")
        try:
            out.append(
                Point(p["frame"], tuple(p.get("offset", (0.0, 0.0, 0.0))), p.get("radius", 0.0))
            )
        except (InvalidParameter, TypeError) as exc:
            key = getattr(exc, "name", "offset")
            raise FieldError(
                (*where, i, key), p.get(key), getattr(exc, "valid", "3 numbers")
            ) from None
    return tuple(out)


def _read_orientation(value: Any, where: Where) -> Orientation:
    if not isinstance(value, Mapping) or "target" not in value:
        raise FieldError(where, value, "a table with a target rotation (3 rows of 3)")
    extra = set(value) - {"target", "weights", "kp", "kv", "scale"}
    if extra:
        raise FieldError((*where, sorted(extra)[0]), value, "target, weights, kp, kv, scale")
    try:
        args = dict(value) | {"target": np.asarray(value["target"], dtype=float)}
        return Orientation(**args)
    except (InvalidParameter, ValueError) as exc:
        key = getattr(exc, "name", "target")
        raise FieldError((*where, key), value.get(key), getattr(exc, "valid", "numbers")) from None


def _read_settings(value: Any, where: Where) -> Any:
    if not isinstance(value, Mapping) or not value:
        raise FieldError(where, value, "tables of settings: " + ", ".join(SETTINGS))
    out = []
    for name, fields in value.items():
        kind = RENAMED_SETTINGS.get(name, name)  # 0.2's [settings.reactive] reads as well
        if kind not in SETTINGS:
            raise FieldError((*where, name), fields, "settings of: " + ", ".join(SETTINGS))
        cls = SETTINGS[kind]
        names = [f.name for f in dataclasses.fields(cls) if f.init]
        if not isinstance(fields, Mapping):
            raise FieldError((*where, name), fields, "a table of settings")
        for key in fields:
            if key not in names:
                raise FieldError((*where, name, key), fields[key], f"a field of {cls.__name__}")
        try:
            out.append(
                cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()})
            )
        except InvalidParameter as exc:
            raise FieldError((*where, name, exc.name), exc.value, exc.valid) from None
    return out[0] if len(out) == 1 else tuple(out)


_READERS: dict[str, Callable[[Any, Where], Any]] = {
    "path": lambda v, w: _read_object(v, PATHS, w),
    "obstacles": _read_obstacles,
    "points": _read_points,
    "orientation": _read_orientation,
    "settings": _read_settings,
}
