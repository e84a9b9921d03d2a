"""A controller in your own loop: ``SingleStepAvoidance.torque(q, v, t=...)`` every millisecond.

    python examples/own_loop.py [--quick]

The Panda holds its tool over a wall while the reference dips behind it; the loop here is a
plain Pinocchio integration (yours would send ``tau`` to the robot and read ``q, v`` back).
Every tick's report says which rung of the fallback ladder gave the torque.
"""

from __future__ import annotations

import sys

import numpy as np

import robots
from avoidance import Line, Point, Wall
from controllers import SingleStepAvoidance

ticks = 300 if "--quick" in sys.argv else 2000
arm = robots.load("panda")
q, v, dt = arm.q0.copy(), np.zeros(arm.nv), 1e-3
tool = arm.ee_position(q)
wall = Wall((0.0, 0.0, 1.0), tool[2] - 0.05, name="table")  # 5 cm under the tool
reference = Line(tool, tool + np.array([0.1, 0.0, -0.15]), 0.3)  # 10 cm into the table
points = [Point("panda_hand_tcp", radius=0.01), Point("panda_link6", radius=0.06)]
ctl = SingleStepAvoidance(arm, obstacles=[wall], points=points, kp=100.0, reference=reference)
lowest = np.inf
for k in range(ticks):
    tau = ctl.torque(q, v, t=k * dt)  # N m, (7,)
    v = v + dt * arm.forward_dynamics(q, v, tau)
    q = arm.integrate(q, v, dt)
    lowest = min(lowest, arm.ee_position(q)[2] - 0.01 - wall.offset)
report = ctl.diagnostics
print(f"{ticks} ticks; closest the tool came to the table: {lowest * 1e3:.2f} mm")
print(f"last tick: {report.fallback}, {report.iterations} iterations, {report.rows_on} rows on")
assert lowest >= -5e-5, lowest
