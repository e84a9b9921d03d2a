"""The terms of the on-line QPs: cost terms and row families, written once for both forms.

Each is a :class:`~avoidance.qp.pieces.Cost` or :class:`~avoidance.qp.pieces.Rows`; the scalar
formulas of their bounds are in :mod:`avoidance.terms.formulas`, the per-tick pair record in
:mod:`avoidance.terms.pairs`. Nothing here knows a controller.
"""

from avoidance.terms.distance import (
    BrakingApproach,
    DistanceBarrier,
    KnotDistance,
    NextTickDistance,
    PairRows,
    TerminalBraking,
)
from avoidance.terms.dynamics import DoubleIntegrator, PlanTorque, TorqueLimits
from avoidance.terms.joints import (
    JointBarrier,
    JointPositionBounds,
    JointVelocityBounds,
    NextTickVelocity,
)
from avoidance.terms.nullspace import GradientProjection, clearance_criterion, clearance_gradient
from avoidance.terms.orientation import Orientation, OrientationTask, orientation_error
from avoidance.terms.pairs import KnotPairs, PairNames, PairTerms, knot_pairs, pair_terms
from avoidance.terms.regularization import Regularization, Smoothing
from avoidance.terms.tasks import AccelerationTask, KnotTracking, TaskTargets

__all__ = [
    "AccelerationTask",
    "BrakingApproach",
    "DistanceBarrier",
    "DoubleIntegrator",
    "GradientProjection",
    "JointBarrier",
    "JointPositionBounds",
    "JointVelocityBounds",
    "KnotDistance",
    "KnotPairs",
    "KnotTracking",
    "NextTickDistance",
    "NextTickVelocity",
    "Orientation",
    "OrientationTask",
    "PairNames",
    "PairRows",
    "PairTerms",
    "PlanTorque",
    "Regularization",
    "Smoothing",
    "TaskTargets",
    "TerminalBraking",
    "TorqueLimits",
    "clearance_criterion",
    "clearance_gradient",
    "knot_pairs",
    "orientation_error",
    "pair_terms",
]
