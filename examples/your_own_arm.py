"""Your own arm: a URDF of three links, a ball in its way, the look-ahead controller, a playback.

    python examples/your_own_arm.py [--quick]

Writes ``three_link.urdf`` (a planar arm of 0.35, 0.3 and 0.2 m links, gravity off: it lies on
a table), runs ``LocalAvoidance`` sweeping the tool along a line that passes through a ball,
with the last link and the tool kept clear, and writes ``playback.html``. ``--quick`` runs the
single-step ``SingleStepAvoidance`` instead: with no look-ahead it stays pressed on the ball while
the reference moves on (218 mm off the line at most, against 82 mm for the look-ahead).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import robots
from avoidance import Line, Point, Sphere
from controllers import LocalAvoidance, Playback, SingleStepAvoidance, simulate
from controllers.experiments.metrics import point_clearances

LINKS = (0.35, 0.3, 0.2)  # m
MASSES = (1.2, 0.9, 0.5)  # kg


def link(i: int) -> str:
    """Link ``i`` and the joint to it: a uniform rod along its own x axis, about z."""
    length, mass, parent = LINKS[i], MASSES[i], "base" if i == 0 else f"link{i}"
    at = 0.0 if i == 0 else LINKS[i - 1]
    inertia = mass * length**2 / 12.0
    return f"""
  <joint name="joint{i + 1}" type="revolute">
    <parent link="{parent}"/><child link="link{i + 1}"/>
    <origin xyz="{at} 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="{20.0 / (i + 1)}" velocity="5"/>
  </joint>
  <link name="link{i + 1}">
    <inertial><origin xyz="{length / 2} 0 0"/><mass value="{mass}"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="{inertia}" iyz="0" izz="{inertia}"/></inertial>
    <visual><origin xyz="{length / 2} 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.02" length="{length}"/></geometry></visual>
  </link>"""


urdf = Path("three_link.urdf")
tool = '<joint name="tool_joint" type="fixed"><parent link="link3"/><child link="tool"/>'
tool += f'<origin xyz="{LINKS[2]} 0 0"/></joint><link name="tool"/>'
body = "".join(link(i) for i in range(3))
urdf.write_text(f'<robot name="three_link"><link name="base"/>{body}{tool}</robot>')
arm = robots.from_urdf(urdf, ee_frame="tool", gravity=(0.0, 0.0, 0.0))
q0 = np.array([0.9, -1.2, -0.8])
start = arm.ee_position(q0)
ball = Sphere(start + np.array([0.15, 0.05, 0.0]), 0.05, name="ball")
reference = Line(start, start + np.array([0.3, 0.1, 0.0]), 1.5)  # through the ball
points = [Point("tool", radius=0.01), Point("link3", radius=0.02)]
form = SingleStepAvoidance if "--quick" in sys.argv else LocalAvoidance
ctl = form(arm, obstacles=[ball], points=points, kp=100.0, reference=reference)
result = simulate(arm, ctl, duration=2.0, q0=q0, reference=reference)
clearance = point_clearances(arm, result.q, [ball], points)  # m, per tick, point and obstacle
deviation = np.linalg.norm(result.ee - result.ee_ref, axis=1).max()
print(
    f"{form.__name__}: nearest {clearance.min() * 1e3:.2f} mm to the ball, "
    f"{deviation * 1e3:.1f} mm at most off the line (the ball is on it)"
)
assert clearance.min() >= -5e-5
page = Playback(result, robot=arm, obstacles=[ball], points=points).save_html("playback.html")
print("wrote", page)
