"""The look-ahead QP: a plan over a horizon of knots, and the rung it falls back to.

- :mod:`.knots`: the knots and a tick's state along them;
- :mod:`.targets`: what the task terms track at the knots, from the call's task;
- :mod:`.pieces`: the QP's pieces at the knots;
- :mod:`.geometry`: the link geometry's pairs at the knots;
- :mod:`.plan`: the plan it returns (:class:`~controllers.online.horizon.plan.JointPlan`);
- :mod:`.ladder`: the QP solved, and the fallback ladder below it;
- :mod:`.qp`: the look-ahead controller, a plan every tick or beside the loop
  (:class:`~controllers.online.horizon.qp.HorizonAvoidance`, the planner of
  :class:`~controllers.LocalAvoidance`; alone, a baseline that does not hold the wall);
- :mod:`.rung`: the single-step rung it falls back to.
"""
