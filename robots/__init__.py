"""armguard robots: the arm models, loaded into Pinocchio, and their closed-form oracles.

- :func:`load` returns a :class:`Robot` for a catalogue name (:func:`available`) or a URDF path.
- :mod:`robots.analytic` holds the closed-form models of the two thesis arms.
- :mod:`robots.errors` holds the one exception hierarchy of armguard (:class:`ArmguardError`).
"""

from robots import analytic
from robots.errors import (
    ArmguardError,
    InvalidParameter,
    MissingDependency,
    ModelError,
    SingularTargetError,
    SolverFailure,
    UnknownFrame,
    UnknownRobot,
    UnreachableError,
)
from robots.loading import RobotEntry, available, entry, from_urdf, load
from robots.robot import Robot

__all__ = [
    "ArmguardError",
    "InvalidParameter",
    "MissingDependency",
    "ModelError",
    "Robot",
    "RobotEntry",
    "SingularTargetError",
    "SolverFailure",
    "UnknownFrame",
    "UnknownRobot",
    "UnreachableError",
    "analytic",
    "available",
    "entry",
    "from_urdf",
    "load",
]
