"""Running scenarios: the registry of methods, one run, its metrics, comparisons, sweeps."""

from controllers.experiments.methods import (
    LOCAL_METHODS,
    METHODS,
    ApproachThenTrack,
    Method,
    method,
    method_names,
    register_method,
    start_configuration,
)
from controllers.experiments.runner import run

__all__ = [
    "LOCAL_METHODS",
    "METHODS",
    "ApproachThenTrack",
    "Method",
    "method",
    "method_names",
    "register_method",
    "run",
    "start_configuration",
]
