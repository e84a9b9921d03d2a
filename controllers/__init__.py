"""armguard controllers: computed torque, simulation, scenarios and the command line.

It builds on :mod:`robots` and :mod:`avoidance`.
"""

from controllers import scenarios
from controllers.computed_torque import ComputedTorque, TrajectoryTracker
from controllers.runner import METHODS, run
from controllers.simulation import SimulationResult, simulate
from robots.errors import ArmguardError, InvalidParameter

__all__ = [
    "METHODS",
    "ArmguardError",
    "ComputedTorque",
    "InvalidParameter",
    "SimulationResult",
    "TrajectoryTracker",
    "run",
    "scenarios",
    "simulate",
]
