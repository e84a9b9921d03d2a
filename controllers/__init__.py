"""armguard controllers: control laws, on-line avoidance, simulation, scenarios, runs, playback.

It builds on :mod:`robots` and :mod:`avoidance`. Its layers, each importing only from those
before it: :mod:`.laws` (computed torque, the thesis's local law), :mod:`.online` (the two
on-line avoidance QPs), :mod:`.plants` (the arm simulated: the model, a mismatched one,
MuJoCo) and :mod:`.simulation` (the closed loop), :mod:`.scenarios` (data),
:mod:`.viz` (figures and meshcat playback), :mod:`.experiments` (the methods, runs, comparisons,
sweeps) and :mod:`.cli` (the ``armguard`` command).
"""

from robots.moved import keep

#: 0.1's module paths, still importable.
keep(
    {
        "controllers.local_avoidance": "controllers.online",
        "controllers.reactive": "controllers.online",
        "controllers.reactive_kernels": "controllers.online.single_step.kernels",
        "controllers.computed_torque": "controllers.laws.computed_torque",
        "controllers.thesis_local": "controllers.laws.thesis_local",
        "controllers.runner": "controllers.experiments.runner",
        "controllers.metrics": "controllers.experiments.metrics",
        "controllers.compare": "controllers.experiments.compare",
        "controllers.variants": "controllers.experiments.variants",
        "controllers.sweeps": "controllers.experiments.sweeps",
        "controllers.plots": "controllers.viz.plots",
        "controllers.playback": "controllers.viz.playback",
        "controllers.static_html": "controllers.viz.static_html",
        "controllers.viewer_server": "controllers.viz.viewer_server",
        "controllers.snapshot": "controllers.viz.snapshot",
    },
    {
        "controllers.local_avoidance": (
            "; its LocalAvoidance is 0.2's two-rate controller, 0.1's is HorizonAvoidance"
        )
    },
)

#: 0.2's on-line modules, before each form had its own folder.
keep(
    {
        f"controllers.online.{old}": f"controllers.online.{new}"
        for old, new in {
            "reactive": "single_step.controller",
            "fused": "single_step.fill",
            "kernels": "single_step.kernels",
            "gatekeeper": "single_step.gate",
            "plan_stops": "single_step.tracked_plan",
            "horizon": "horizon.knots",
            "horizon_pieces": "horizon.pieces",
            "horizon_qp": "horizon.qp",
            "rung": "horizon.rung",
            "plan": "horizon.plan",
            "plan_geometry": "horizon.geometry",
            "local": "two_rate.controller",
            "planners": "two_rate.planners",
        }.items()
    },
    since="0.3",
)

from controllers import scenarios  # noqa: E402 (after the old paths are kept)
from controllers.experiments import LOCAL_METHODS, METHODS, ApproachThenTrack, run  # noqa: E402
from controllers.experiments.scenario_files import (  # noqa: E402
    ScenarioFileError,
    read_scenario,
    scenario_text,
    write_scenario,
)
from controllers.experiments.sweeps import SweepInterrupted, sweep  # noqa: E402
from controllers.laws import ComputedTorque, ThesisLocal, TrajectoryTracker  # noqa: E402
from controllers.online import (  # noqa: E402
    FALLBACKS,
    RENAMED,
    SINGLE_STEP_FALLBACKS,
    JointPlan,
    LocalAvoidance,
    LocalSettings,
    SingleStepAvoidance,
    SingleStepSettings,
    TickReport,
)
from controllers.online.observer import DisturbanceObserver  # noqa: E402
from controllers.plants import (  # noqa: E402
    PLANTS,
    Mismatch,
    MismatchedPlant,
    PinocchioPlant,
    Plant,
    make_plant,
)
from controllers.simulation import SimulationResult, simulate  # noqa: E402
from controllers.viz import Playback, ViewerServer  # noqa: E402
from robots.errors import ArmguardError, InvalidParameter, SolverFailure  # noqa: E402
from robots.moved import renamed  # noqa: E402

__all__ = [
    "FALLBACKS",
    "LOCAL_METHODS",
    "METHODS",
    "PLANTS",
    "SINGLE_STEP_FALLBACKS",
    "ApproachThenTrack",
    "ArmguardError",
    "ComputedTorque",
    "DisturbanceObserver",
    "InvalidParameter",
    "JointPlan",
    "LocalAvoidance",
    "LocalSettings",
    "Mismatch",
    "MismatchedPlant",
    "PinocchioPlant",
    "Plant",
    "Playback",
    "ScenarioFileError",
    "SimulationResult",
    "SingleStepAvoidance",
    "SingleStepSettings",
    "SolverFailure",
    "SweepInterrupted",
    "ThesisLocal",
    "TickReport",
    "TrajectoryTracker",
    "ViewerServer",
    "make_plant",
    "read_scenario",
    "run",
    "scenario_text",
    "scenarios",
    "simulate",
    "sweep",
    "write_scenario",
]


def _baseline(name: str):
    """``HorizonAvoidance``, with a warning: a baseline that does not hold the wall (0.3)."""
    from controllers.online import baseline

    return baseline(name, "controllers")


#: 0.2's names of the single-step form, kept for one release (a DeprecationWarning).
__getattr__ = renamed(__name__, RENAMED, otherwise=_baseline)
