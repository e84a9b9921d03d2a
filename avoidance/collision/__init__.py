"""The robot's own collision geometry against obstacles and itself.

- :mod:`~avoidance.collision.pairs`: :class:`CollisionPairs` (the URDF's geometry as convex
  hulls, through coal), each pair's :class:`Contact` and the rows' terms (:class:`PairTerms`);
- :mod:`~avoidance.collision.capsule_pairs`: :class:`CapsulePairs`, the same with every body as
  a capsule that holds its geometry, computed by compiled kernels
  (:mod:`~avoidance.collision.capsule_kernels`; the fit: :mod:`~avoidance.collision.capsules`);
- :mod:`~avoidance.collision.twins`: obstacles and robot geometry as coal shapes;
- :mod:`~avoidance.collision.selection`: which geometry, which self-collision pairs;
- :mod:`~avoidance.collision.kernels`: the rows from the witness points (numba).
"""

from avoidance.collision.capsule_pairs import CapsulePairs
from avoidance.collision.capsules import LinkCapsule, fit_capsule, link_capsules
from avoidance.collision.pairs import COAL_TOLERANCE, CollisionPairs, Contact, PairTerms
from avoidance.collision.selection import urdf_geometry
from avoidance.collision.twins import coal_twin

__all__ = ["COAL_TOLERANCE", "CapsulePairs", "CollisionPairs", "Contact", "LinkCapsule"]
__all__ += ["PairTerms", "coal_twin", "fit_capsule", "link_capsules", "urdf_geometry"]
