"""The single-step form: one QP on this tick's joint accelerations, its fill and its safety gate.

- :mod:`.controller`: :class:`~controllers.online.single_step.controller.SingleStepAvoidance`,
  the controller, and the pieces of its QP;
- :mod:`.fill` and :mod:`.kernels`: the QP's data filled in place by compiled kernels;
- :mod:`.gate`: every command part of a verified stop;
- :mod:`.tracked_plan`: a look-ahead plan's stops, as the gate checks them when the tick
  tracks one.
"""
