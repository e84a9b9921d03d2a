"""Global (off-line) planning: the whole path planned clear of the walls before the motion.

:func:`~avoidance.planning.planner.plan` dispatches to ``"global-clip"`` (:mod:`.clip`) or
``"global-optimize"`` (:mod:`.optimize` on the fixed structure of :mod:`.structure`, solved by
:class:`~avoidance.qp.OsqpWorkspace`); :mod:`.clearance` checks a trajectory between ticks.
"""

from avoidance.planning.clearance import trajectory_clearance
from avoidance.planning.optimize import OptimizeSettings
from avoidance.planning.planner import plan
from avoidance.planning.result import METHODS, Plan, PlanningError

__all__ = ["METHODS", "OptimizeSettings", "Plan", "PlanningError", "plan", "trajectory_clearance"]
