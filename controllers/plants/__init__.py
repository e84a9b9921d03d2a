"""Plants for :func:`~controllers.simulate` and :func:`~controllers.run`: what the arm really is.

The arm a controller drives need not be its model:

- :class:`PinocchioPlant` (``"exact"``): the controller's own model, Pinocchio's ABA;
- :class:`MismatchedPlant` (``"mismatch"``, ``"payload"``): a changed copy of it
  (:class:`Mismatch`: heavier links, a payload, joint friction, a late and noisy state);
- :class:`~controllers.plants.mujoco_plant.MujocoPlant` (``"mujoco"``): MuJoCo on the same
  URDF (the optional extra ``armguard[mujoco]``).

:func:`make_plant` builds one from its name, or passes a :class:`Plant` through.
"""

from __future__ import annotations

from typing import Any

from controllers.plants.base import INTEGRATORS, PinocchioPlant, Plant
from controllers.plants.mismatch import Mismatch, MismatchedPlant, scaled_model
from robots.errors import InvalidParameter
from robots.robot import Robot

__all__ = [
    "INTEGRATORS",
    "MISMATCHES",
    "PLANTS",
    "Mismatch",
    "MismatchedPlant",
    "PinocchioPlant",
    "Plant",
    "make_plant",
    "scaled_model",
]

#: The named mismatches: ``"mismatch"`` is 20 % more mass and rotational inertia on every link,
#: 0.5 N m s/rad of viscous friction on every joint and the state one period late;
#: ``"payload"`` is that and a 0.5 kg point mass at the tool.
MISMATCHES = {
    "mismatch": Mismatch(mass_scale=1.2, viscous=0.5, delay=1),
    "payload": Mismatch(mass_scale=1.2, viscous=0.5, delay=1, payload=0.5),
}
#: The plants :func:`make_plant` knows by name.
PLANTS = ("exact", *MISMATCHES, "mujoco")


def make_plant(
    plant: str | Plant | Mismatch | None,
    robot: Robot,
    *,
    integrator: str = "rk4",
    substeps: int = 1,
) -> Plant:
    """The plant ``plant`` names for ``robot``.

    Args:
        plant: A name of :data:`PLANTS`, a :class:`Mismatch`, a :class:`Plant` (returned as
            it is) or None (``"exact"``).
        robot: The controller's arm.
        integrator: ``"rk4"`` or ``"euler"``, for the Pinocchio plants.
        substeps: Integration steps per control period.

    Raises:
        InvalidParameter: an unknown name or type.
        MissingDependency: ``"mujoco"`` without the ``mujoco`` package (its message says how
            to install it; an :class:`~robots.errors.ArmguardError` and a
            ``ModuleNotFoundError``).
    """
    if plant is None or plant == "exact":
        return PinocchioPlant(robot, integrator=integrator, substeps=substeps)
    if isinstance(plant, Mismatch):
        return MismatchedPlant(robot, plant, integrator=integrator, substeps=substeps)
    if isinstance(plant, str) and plant in MISMATCHES:
        return MismatchedPlant(robot, MISMATCHES[plant], integrator=integrator, substeps=substeps)
    if plant == "mujoco":
        from controllers.plants.mujoco_plant import MujocoPlant

        return MujocoPlant(robot, substeps=substeps)
    if isinstance(plant, Plant) and not isinstance(plant, str):
        return plant
    raise InvalidParameter("plant", plant, _valid())


def _valid() -> str:
    names = ", ".join(map(repr, PLANTS))
    return f"one of {names}, a controllers.plants.Mismatch or a controllers.plants.Plant"


def __getattr__(name: str) -> Any:  # MujocoPlant without importing mujoco up front
    if name == "MujocoPlant":
        from controllers.plants.mujoco_plant import MujocoPlant

        return MujocoPlant
    raise AttributeError(name)
