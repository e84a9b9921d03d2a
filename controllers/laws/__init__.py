"""Control laws without a QP: computed torque, trajectory tracking, the thesis's local law."""

from controllers.laws.computed_torque import ComputedTorque, TrajectoryTracker
from controllers.laws.thesis_local import ThesisLocal

__all__ = ["ComputedTorque", "ThesisLocal", "TrajectoryTracker"]
