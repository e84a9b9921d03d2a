"""Verified stops: the arm brought to rest along a joint path, checked on the model.

- :mod:`~avoidance.stops.paths`: the joint paths a stop follows (:class:`JointPath`);
- :mod:`~avoidance.stops.scaling`: slowing along a path within the torque limits;
- :mod:`~avoidance.stops.levers`: how far a point curves off a chord (bounds from the chain);
- :mod:`~avoidance.stops.verifier`: a stop checked (:class:`StopVerifier`, :class:`StopCheck`);
- :mod:`~avoidance.stops.brake`: the plain brake, rolled out on the model;
- :mod:`~avoidance.stops.cover`: link capsules as the spheres a stop checks;
- :mod:`~avoidance.stops.geometry_clearance`: convex hulls and self pairs along a stop (coal at
  the samples, separating planes between them).
"""

from avoidance.stops.paths import JointPath
from avoidance.stops.verifier import StopCheck, StopVerifier

__all__ = ["JointPath", "StopCheck", "StopVerifier"]
