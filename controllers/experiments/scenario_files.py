"""A scenario as a TOML file: a user's own cell without Python, and every built-in written out.

``armguard run cell.toml`` (and ``compare``, ``sweep``) take a file where they take a name;
``armguard export NAME`` writes a built-in scenario as a file that reads back into the same run,
bit for bit. The file's fields are the :class:`~controllers.scenarios.Scenario`'s, with
``obstacles`` for its ``walls``; paths, obstacles and motions are tables with a ``kind`` and the
arguments of their class (docs/guides/scenario-files.md has the whole format).

A bad file raises :class:`ScenarioFileError`, one line: the file, the line of the bad field (for
a syntax error, the parser's), the field, its value and what is valid.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from controllers.experiments.scenario_data import FieldError, scenario_data, scenario_from_data
from controllers.experiments.toml_text import dumps, key_lines, line_of
from controllers.scenarios import Scenario, get
from robots.errors import InvalidParameter

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover (Python 3.10)
    import tomli as tomllib

__all__ = ["ScenarioFileError", "read_scenario", "resolve_scenario", "scenario_from_text"]
__all__ += ["scenario_text", "write_scenario"]

#: What a file says on top of itself.
HEADER = """armguard scenario file: armguard run {name}.toml (docs/guides/scenario-files.md)
SI units: m, rad, s; kp in 1/s^2, kv in 1/s."""


class ScenarioFileError(InvalidParameter):
    """A scenario file that cannot be read.

    Attributes:
        file: The file (or ``"<text>"``).
        line: The line of the bad field (1-based), or None where no line holds it.
        name, value, valid: The field (``"obstacles[1].radius"``), its value, what is valid.
    """

    def __init__(
        self, file: str, line: int | None, name: str, value: Any, valid: str, message: str = ""
    ) -> None:
        super().__init__(name, value, valid)
        self.file, self.line = file, line
        at = f"{file}:{line}" if line is not None else file
        self.args = (f"{at}: {message or self.args[0]}",)


def scenario_text(scenario: Scenario | str) -> str:
    """``scenario`` (or a registered name) as the text of a scenario file."""
    sc = get(scenario) if isinstance(scenario, str) else scenario
    return dumps(scenario_data(sc), HEADER.format(name=sc.name))


def write_scenario(scenario: Scenario | str, path: str | os.PathLike) -> Path:
    """Write ``scenario`` to ``path`` as a scenario file; returns the path."""
    out = Path(path)
    out.write_text(scenario_text(scenario))
    return out


def scenario_from_text(text: str, source: str = "<text>", folder: Path | None = None) -> Scenario:
    """The scenario a file's ``text`` describes.

    Args:
        text: The file's content (TOML).
        source: Its name in error messages.
        folder: Where a relative URDF path (``robot = "arm.urdf"``) is taken from (default the
            working directory).

    Raises:
        ScenarioFileError: not TOML, or a field that is missing, unknown or invalid.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        line = getattr(exc, "lineno", None) or _parser_line(str(exc))
        message = f"not TOML: {exc}"
        raise ScenarioFileError(source, line, "file", source, "TOML", message) from None
    robot = data.get("robot")
    if folder is not None and isinstance(robot, str) and robot.endswith(".urdf"):
        data["robot"] = str((folder / robot).resolve())
    try:
        return scenario_from_data(data)
    except FieldError as exc:
        line = line_of(key_lines(text), exc.where)
        raise ScenarioFileError(source, line, exc.name, exc.value, exc.valid) from None


def _parser_line(message: str) -> int | None:
    """The line in a ``tomllib`` message: ``"... (at line 3, column 7)"``."""
    _, found, rest = message.partition("at line ")
    digits = rest.split(",")[0].strip()
    return int(digits) if found and digits.isdigit() else None


def read_scenario(path: str | os.PathLike) -> Scenario:
    """The scenario in the file at ``path`` (see :func:`scenario_from_text`)."""
    file = Path(path)
    try:
        text = file.read_text()
    except OSError as exc:
        message = f"cannot read it ({exc.strerror})"
        raise ScenarioFileError(str(file), None, "file", str(file), "a file", message) from None
    return scenario_from_text(text, str(file), file.parent)


def resolve_scenario(scenario: Scenario | str | os.PathLike) -> Scenario:
    """A scenario, a registered name, or the path of a scenario file (``.toml``)."""
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, os.PathLike) or (
        isinstance(scenario, str) and scenario.endswith(".toml")
    ):
        return read_scenario(scenario)
    if not isinstance(scenario, str):
        valid = "a Scenario, a registered name or the path of a scenario file (.toml)"
        raise InvalidParameter("scenario", scenario, valid)
    return get(scenario)
