r"""Closed-form models of the two thesis arms, in pure numpy (SPEC sections 1-4).

They exist as independent oracles for the Pinocchio models and for analytic inverse kinematics;
the library's engine is Pinocchio. Everything is SI (m, rad, kg, N m) and in the **world frame**
of the matching URDF model:

- :data:`planar_2link`: the 2-link planar arm, world = the thesis's base frame, the arm in the
  plane z = 0, gravity along -y. Points are 3-vectors (z = 0); inputs may also be given as (x, y).
- :data:`crs_3dof`: the CRS-like articulated arm (waist, shoulder, elbow), Craig's modified D-H
  with :math:`\alpha_1 = -90^\circ` (positive :math:`\theta_2` swings the arm down). World = the
  floor frame of Fig 4.12: the thesis's frame 0 sits at the shoulder, ``base_height`` = l1 above
  the world origin. Gravity along -z.

Dynamics are those of uniform slender rods with the centre of mass at half length, and for the CRS
arm a direct-drive motor inertia (``armature``) on each joint. Two torque equations printed in the
thesis are wrong (SPEC 4.2, 4.3); these follow the physics.

Notation: ``c12 = cos(q1 + q2)``, ``s23 = sin(q2 + q3)``, ... ``coriolis(q, v)`` returns the vector
:math:`C(q, \dot q)\dot q` (Craig's :math:`B(q)[\dot q\dot q] + C(q)[\dot q^2]`).
"""

from robots.analytic.common import G0, INCH, wrap_angle
from robots.analytic.crs import CrsThreeDof, crs_3dof
from robots.analytic.planar import PlanarTwoLink, planar_2link

__all__ = ["G0", "INCH", "CrsThreeDof", "PlanarTwoLink", "crs_3dof", "planar_2link", "wrap_angle"]
