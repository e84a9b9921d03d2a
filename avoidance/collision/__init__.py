"""The robot's own collision geometry against obstacles and itself, through coal.

- :mod:`~avoidance.collision.pairs`: :class:`CollisionPairs`, each pair's :class:`Contact` and
  the rows' terms (:class:`PairTerms`);
- :mod:`~avoidance.collision.twins`: obstacles and robot geometry as coal shapes;
- :mod:`~avoidance.collision.kernels`: the rows from the witness points (numba).
"""

from avoidance.collision.pairs import COAL_TOLERANCE, CollisionPairs, Contact, PairTerms
from avoidance.collision.twins import coal_twin

__all__ = ["COAL_TOLERANCE", "CollisionPairs", "Contact", "PairTerms", "coal_twin"]
