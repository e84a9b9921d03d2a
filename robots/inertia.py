"""A model whose links are heavier: the plant a controller's model may understate.

:func:`heavier_model` scales every link's mass and its rotational inertia about its centre of
mass by one factor, the centres of mass where they are. A mismatched plant is built from it
(``controllers.plants.scaled_model``), and so is the plant a stop is rolled out on when the
safety gate is told the arm may be heavier than its model (``stop_model_error``).
"""

from __future__ import annotations

import pinocchio as pin

from robots.errors import InvalidParameter

__all__ = ["heavier_model"]


def heavier_model(model: pin.Model, mass_scale: float) -> pin.Model:
    """A copy of ``model`` with each link's mass and rotational inertia times ``mass_scale``.

    Raises:
        InvalidParameter: ``mass_scale`` not positive.
    """
    if not mass_scale > 0.0:
        raise InvalidParameter("mass_scale", mass_scale, "a positive factor")
    heavy = model.copy()
    for i in range(1, heavy.njoints):
        inertia = heavy.inertias[i]
        heavy.inertias[i] = pin.Inertia(
            inertia.mass * mass_scale, inertia.lever.copy(), inertia.inertia * mass_scale
        )
    return heavy
