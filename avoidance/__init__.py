"""armguard avoidance: obstacles, reference paths, clearance and the global (off-line) planner.

It builds on :mod:`robots`; :mod:`controllers` builds on it.
"""

from avoidance.geometry import Obstacle, Point, Sphere, Wall, tool_point
from avoidance.joint_reference import JointReference, ik_along, solve_ik
from avoidance.paths import (
    Circle,
    Clipped,
    Hold,
    Line,
    Path,
    Polygon,
    Sequence,
    Shifted,
    path_centre,
    thesis_reference,
)
from avoidance.planner import METHODS, OptimizeSettings, Plan, PlanningError, plan
from avoidance.points import PointSet, obstacle_distances, wall_distances
from avoidance.trajectory import JointTrajectory, central_differences
from robots.errors import ArmguardError, InvalidParameter, SolverFailure

__all__ = [
    "METHODS",
    "ArmguardError",
    "Circle",
    "Clipped",
    "Hold",
    "InvalidParameter",
    "JointReference",
    "JointTrajectory",
    "Line",
    "Obstacle",
    "OptimizeSettings",
    "Path",
    "Plan",
    "PlanningError",
    "Point",
    "PointSet",
    "Polygon",
    "Sequence",
    "Shifted",
    "SolverFailure",
    "Sphere",
    "Wall",
    "central_differences",
    "ik_along",
    "obstacle_distances",
    "path_centre",
    "plan",
    "solve_ik",
    "thesis_reference",
    "tool_point",
    "wall_distances",
]
