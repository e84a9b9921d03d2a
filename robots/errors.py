"""The one exception hierarchy of armguard.

Every error armguard raises on purpose derives from :class:`ArmguardError`, so a caller can catch
them all with one ``except``. Each subclass keeps the facts of the failure as attributes (the
field, the value, what is valid) and says them in its message. The subclasses that stand for bad
arguments also derive from the matching built-in (``ValueError``, ``LookupError``), so code that
already catches those keeps working.

``avoidance`` and ``controllers`` re-export this module's names; it lives in ``robots`` because
imports flow one way (``robots`` <- ``avoidance`` <- ``controllers``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

__all__ = [
    "ArmguardError",
    "InvalidParameter",
    "MissingDependency",
    "ModelError",
    "SingularTargetError",
    "SolverFailure",
    "UnknownFrame",
    "UnknownRobot",
    "UnreachableError",
]


def _short(value: Any, limit: int = 80) -> str:
    """Return a one-line, bounded ``repr`` of ``value`` for error messages."""
    if isinstance(value, np.ndarray):
        text = np.array2string(value, precision=6, separator=", ", threshold=12)
    else:
        text = repr(value)
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _names(names: Iterable[str], limit: int = 40) -> str:
    names = sorted(names)
    shown = ", ".join(names[:limit])
    return shown + (f", ... ({len(names) - limit} more)" if len(names) > limit else "")


class ArmguardError(Exception):
    """Root of every error that armguard raises on purpose."""


class InvalidParameter(ArmguardError, ValueError):
    """An argument has a wrong type, shape or value.

    Attributes:
        name: The argument's name as the caller wrote it (e.g. ``"q"``, ``"kp"``).
        value: The offending value.
        valid: What would have been accepted, in words.
    """

    def __init__(self, name: str, value: Any, valid: str) -> None:
        self.name = name
        self.value = value
        self.valid = valid
        super().__init__(f"{name}={_short(value)} is invalid: expected {valid}")


class MissingDependency(ArmguardError, ModuleNotFoundError):
    """An optional package a feature needs is not installed.

    Attributes:
        package: The package to install (``"mujoco"``).
        feature: What needs it.
        extra: The armguard extra that installs it (``pip install 'armguard[EXTRA]'``).
    """

    def __init__(self, package: str, feature: str, extra: str) -> None:
        self.package, self.feature, self.extra = package, feature, extra
        super().__init__(
            f"{feature} needs the optional package {package}: pip install 'armguard[{extra}]' "
            f"(or pip install {package})",
            name=package,
        )


class UnknownRobot(ArmguardError, LookupError):
    """A robot name that :func:`robots.load` does not know.

    Attributes:
        name: The name asked for.
        available: Every name that would have worked.
    """

    def __init__(self, name: str, available: Sequence[str], reason: str = "") -> None:
        self.name = name
        self.available = tuple(available)
        why = f" ({reason})" if reason else ""
        super().__init__(
            f"unknown robot {name!r}{why}; available: {_names(self.available)}; "
            "or pass the path of a .urdf file"
        )

    def __str__(self) -> str:  # LookupError would quote the message like a key
        return str(self.args[0])


class UnknownFrame(ArmguardError, LookupError):
    """A frame name that the robot's model does not have.

    Attributes:
        name: The frame asked for.
        robot: The robot's name.
        available: The frame names of that model.
    """

    def __init__(self, name: str, robot: str, available: Sequence[str]) -> None:
        self.name = name
        self.robot = robot
        self.available = tuple(available)
        super().__init__(
            f"robot {robot!r} has no frame {name!r}; its frames: {_names(self.available)}"
        )

    def __str__(self) -> str:
        return str(self.args[0])


class ModelError(ArmguardError):
    """A robot description that cannot be loaded (missing file, not XML, no joints...).

    Attributes:
        path: The file that was read.
        reason: What is wrong with it.
    """

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"cannot load robot model {path!r}: {reason}")


class UnreachableError(ArmguardError, ValueError):
    """An inverse-kinematics target outside the workspace.

    Attributes:
        point: The target (world frame, m), shape (3,).
        distance: The target's distance from the arm's base point (m).
        reach: The reachable range ``(inner, outer)`` of that distance (m).
        excess: How far out of reach the target is (m, > 0).
    """

    def __init__(
        self,
        point: np.ndarray,
        distance: float,
        reach: tuple[float, float],
        excess: float,
        what: str = "",
    ) -> None:
        self.point = np.array(point, dtype=float)
        self.distance = float(distance)
        self.reach = (float(reach[0]), float(reach[1]))
        self.excess = float(excess)
        where = what or (
            f"its distance {self.distance:.6g} m from the base is outside the reachable "
            f"range [{self.reach[0]:.6g}, {self.reach[1]:.6g}] m"
        )
        super().__init__(
            f"target {_short(self.point)} is unreachable by {self.excess:.6g} m: {where}"
        )


class SingularTargetError(ArmguardError, ValueError):
    """An inverse-kinematics target at which some joint angle is undetermined.

    Attributes:
        point: The target (world frame, m), shape (3,).
        reason: Which joint is undetermined and why.
    """

    def __init__(self, point: np.ndarray, reason: str) -> None:
        self.point = np.array(point, dtype=float)
        self.reason = reason
        super().__init__(f"target {_short(self.point)} is a singular point: {reason}")


class SolverFailure(ArmguardError):
    """A QP solve failed and the caller asked not to fall back (``strict`` mode).

    Attributes:
        status: The solver's status text (e.g. ``"maximum iterations reached"``).
        iterations: Iterations the solver ran.
        rows: Names of the constraint rows found violated or in conflict (may be empty).
    """

    def __init__(self, status: str, iterations: int, rows: Sequence[str] = ()) -> None:
        self.status = str(status)
        self.iterations = int(iterations)
        self.rows = list(rows)
        where = f"; rows: {', '.join(self.rows[:6])}" if self.rows else ""
        more = f" (+{len(self.rows) - 6} more)" if len(self.rows) > 6 else ""
        super().__init__(
            f"QP solver failed: {self.status} after {self.iterations} iterations{where}{more}"
        )
