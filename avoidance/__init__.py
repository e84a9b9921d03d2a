"""armguard avoidance: obstacles, reference paths, clearance and the global (off-line) planner.

It builds on :mod:`robots`; :mod:`controllers` builds on it.
"""

from avoidance.geometry import Obstacle, Point, Sphere, Wall, tool_point
from avoidance.joint_reference import JointReference, ik_along, solve_ik
from avoidance.motions import ConstantVelocity, Motion, Ramp, Sinusoid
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
from avoidance.planning import (
    METHODS,
    OptimizeSettings,
    Plan,
    PlanningError,
    plan,
    trajectory_clearance,
)
from avoidance.points import PointSet, obstacle_distances, wall_distances
from avoidance.shapes import Box, Capsule, ConvexMesh, ConvexSolid, Cylinder
from avoidance.trajectory import JointTrajectory, central_differences
from avoidance.turns import Spin, Swing
from robots.errors import ArmguardError, InvalidParameter, SolverFailure
from robots.moved import keep

#: 0.1's module paths, still importable.
keep({"avoidance.planner": "avoidance.planning", "avoidance.sparse": "avoidance.qp.sparse"})

__all__ = [
    "METHODS",
    "ArmguardError",
    "Box",
    "Capsule",
    "Circle",
    "Clipped",
    "ConstantVelocity",
    "ConvexMesh",
    "ConvexSolid",
    "Cylinder",
    "Hold",
    "InvalidParameter",
    "JointReference",
    "JointTrajectory",
    "Line",
    "Motion",
    "Obstacle",
    "OptimizeSettings",
    "Path",
    "Plan",
    "PlanningError",
    "Point",
    "PointSet",
    "Polygon",
    "Ramp",
    "Sequence",
    "Shifted",
    "Sinusoid",
    "SolverFailure",
    "Sphere",
    "Spin",
    "Swing",
    "Wall",
    "central_differences",
    "ik_along",
    "obstacle_distances",
    "path_centre",
    "plan",
    "solve_ik",
    "thesis_reference",
    "tool_point",
    "trajectory_clearance",
    "wall_distances",
]
