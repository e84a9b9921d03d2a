"""armguard controllers: control, avoidance on-line, simulation, scenarios, sweeps, playback, CLI.

It builds on :mod:`robots` and :mod:`avoidance`.
"""

from controllers import scenarios
from controllers.computed_torque import ComputedTorque, TrajectoryTracker
from controllers.local_avoidance import FALLBACKS, LocalAvoidance, LocalSettings
from controllers.playback import Playback
from controllers.reactive import REACTIVE_FALLBACKS, ReactiveAvoidance, ReactiveSettings
from controllers.runner import LOCAL_METHODS, METHODS, ApproachThenTrack, run
from controllers.simulation import SimulationResult, simulate
from controllers.sweeps import SweepInterrupted, sweep
from controllers.thesis_local import ThesisLocal
from controllers.viewer_server import ViewerServer
from robots.errors import ArmguardError, InvalidParameter, SolverFailure

__all__ = [
    "FALLBACKS",
    "LOCAL_METHODS",
    "METHODS",
    "REACTIVE_FALLBACKS",
    "ApproachThenTrack",
    "ArmguardError",
    "ComputedTorque",
    "InvalidParameter",
    "LocalAvoidance",
    "LocalSettings",
    "Playback",
    "ReactiveAvoidance",
    "ReactiveSettings",
    "SimulationResult",
    "SolverFailure",
    "SweepInterrupted",
    "ThesisLocal",
    "TrajectoryTracker",
    "ViewerServer",
    "run",
    "scenarios",
    "simulate",
    "sweep",
]
