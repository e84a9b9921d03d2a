"""Control laws without a QP: computed torque, tracking, the thesis's local law, the brake."""

from controllers.laws.computed_torque import ComputedTorque, TrajectoryTracker
from controllers.laws.plain_brake import PlainBrake
from controllers.laws.thesis_local import ThesisLocal

__all__ = ["ComputedTorque", "PlainBrake", "ThesisLocal", "TrajectoryTracker"]
