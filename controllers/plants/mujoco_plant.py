"""The arm simulated by MuJoCo from the same URDF (the optional extra ``armguard[mujoco]``).

For users who simulate in MuJoCo and want to see armguard's controllers there. The URDF the
robot was loaded from is given to MuJoCo's URDF compiler with what the dynamics do not need
taken out, and what Pinocchio's model has put in:

- the visual and collision geometry, transmissions and Gazebo tags are dropped (MuJoCo computes
  nothing from geometry here: contacts are off), and so are the joints' ``<dynamics>`` (damping
  and friction: Pinocchio's ABA has none);
- the joints locked out of the Pinocchio model (:attr:`~robots.Robot.locked_joints`, the
  Panda's fingers) become fixed joints at the value they are held at;
- gravity and the motor inertia (``armature``) are Pinocchio's; joint limits are not
  enforced (Pinocchio's plant does not either);
- the torque is applied as a generalised force (``qfrc_applied``), held over the period;
  MuJoCo's RK4 integrates it in ``substeps`` steps of ``dt / substeps``.

On the exact model it reproduces :class:`~controllers.plants.PinocchioPlant` to round-off (the
tests check the accelerations against Pinocchio's ABA to 1e-6 and whole runs to 1e-6 m).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any

import numpy as np
import pinocchio as pin

from controllers.plants.base import check_substeps
from robots.errors import MissingDependency, ModelError
from robots.robot import Robot

try:
    import mujoco
except ModuleNotFoundError as exc:  # depends on the installation (tested with it hidden)
    raise MissingDependency("mujoco", "the MuJoCo plant", "mujoco") from exc

__all__ = ["MujocoPlant", "mujoco_urdf"]

_DROPPED = ("visual", "collision")
_TOP_DROPPED = ("transmission", "gazebo", "ros2_control")


class MujocoPlant:
    """The arm in MuJoCo, from the URDF ``robot`` was loaded from.

    Args:
        robot: The controller's arm (loaded from a URDF: ``robot.urdf_path``).
        substeps: MuJoCo steps per control period (>= 1).

    Attributes:
        name: ``"mujoco"``.
        model: The compiled ``mujoco.MjModel``.
        data: Its ``mujoco.MjData``.
        qpos_index: For each Pinocchio joint, in order, its address in MuJoCo's ``qpos``.
        dof_index: Its address in MuJoCo's ``qvel`` (and ``qfrc_applied``).

    Raises:
        ModelError: the robot has no URDF, or MuJoCo's joints are not the model's.
    """

    name = "mujoco"

    def __init__(self, robot: Robot, *, substeps: int = 1) -> None:
        if robot.urdf_path is None:
            raise ModelError(robot.name, "the MuJoCo plant needs the URDF the robot came from")
        self.robot, self.substeps = robot, check_substeps(substeps)
        self.model = mujoco.MjModel.from_xml_string(mujoco_urdf(robot))
        self.model.opt.gravity[:] = robot.model.gravity.linear
        self.model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
        self.model.opt.disableflags |= (
            mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_LIMIT
        )
        self.qpos_index, self.dof_index = self._joint_map(robot)
        self.model.dof_armature[self.dof_index] = robot.model.armature
        self.model.dof_damping[:] = 0.0
        self.model.dof_frictionloss[:] = 0.0
        self.data = mujoco.MjData(self.model)

    def __repr__(self) -> str:
        return f"MujocoPlant({self.robot.name!r}, mujoco {mujoco.__version__})"

    def _joint_map(self, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
        names = [robot.model.names[j] for j in range(1, robot.model.njoints)]
        if any(robot.model.joints[j].nq != 1 for j in range(1, robot.model.njoints)):
            raise ModelError(robot.name, "the MuJoCo plant takes one-DOF joints only")
        if self.model.njnt != len(names):
            mine = [
                mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_JOINT, i)
                for i in range(self.model.njnt)
            ]
            raise ModelError(robot.name, f"MuJoCo's joints {mine} are not the model's {names}")
        ids = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
        if min(ids) < 0:
            raise ModelError(robot.name, f"a joint of {names} is missing in MuJoCo's model")
        qpos = np.array([self.model.jnt_qposadr[i] for i in ids])
        dofs = np.array([self.model.jnt_dofadr[i] for i in ids])
        return qpos, dofs

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Start from ``(q, v)`` (rad, rad/s)."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self.qpos_index] = q
        self.data.qvel[self.dof_index] = v
        mujoco.mj_forward(self.model, self.data)

    def step(self, tau: np.ndarray, dt: float) -> None:
        """``substeps`` MuJoCo RK4 steps of ``dt / substeps`` (s) with ``tau`` (N m) held."""
        self.model.opt.timestep = dt / self.substeps
        self.data.qfrc_applied[:] = 0.0
        self.data.qfrc_applied[self.dof_index] = tau
        mujoco.mj_step(self.model, self.data, nstep=self.substeps)

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """MuJoCo's joint acceleration (rad/s^2) at ``(q, v)`` under ``tau``, (nv,).

        Its forward dynamics, in the Pinocchio model's joint order; the plant's state is kept.
        """
        scratch = mujoco.MjData(self.model)
        scratch.qpos[self.qpos_index], scratch.qvel[self.dof_index] = q, v
        scratch.qfrc_applied[self.dof_index] = tau
        mujoco.mj_forward(self.model, scratch)
        return scratch.qacc[self.dof_index].copy()

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The true ``(q, v)``, in the Pinocchio model's joint order."""
        return self.data.qpos[self.qpos_index].copy(), self.data.qvel[self.dof_index].copy()

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """What the controller reads: the true state."""
        return self.state()

    def describe(self) -> dict[str, Any]:
        """``{"plant": "mujoco", "mujoco": version, "integrator": "RK4", "substeps": ...}``."""
        return {
            "plant": self.name,
            "mujoco": mujoco.__version__,
            "integrator": "RK4",
            "substeps": self.substeps,
        }


def mujoco_urdf(robot: Robot) -> str:
    """The robot's URDF as MuJoCo's compiler is given it (the module docstring)."""
    tree = ET.parse(robot.urdf_path)
    root = tree.getroot()
    for tag in _TOP_DROPPED:
        for element in root.findall(tag):
            root.remove(element)
    for link in root.findall("link"):
        for tag in _DROPPED:
            for element in link.findall(tag):
                link.remove(element)
        _positive_inertia(link.find("inertial/inertia"))
    for joint in root.findall("joint"):
        for element in joint.findall("dynamics") + joint.findall("mimic"):
            joint.remove(element)
        name = joint.get("name")
        if name in robot.locked_joints:
            _lock(joint, robot.locked_joints[name])
    compiler = ET.SubElement(ET.SubElement(root, "mujoco"), "compiler")
    compiler.set("discardvisual", "true")
    compiler.set("balanceinertia", "false")
    compiler.set("fusestatic", "false")
    compiler.set("inertiafromgeom", "false")
    return ET.tostring(root, encoding="unicode")


_INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
_TINY_INERTIA = 1e-12  # kg m^2


def _positive_inertia(element: ET.Element | None) -> None:
    """An inertia MuJoCo accepts: no principal moment of zero.

    A thin rod's zero moment about its axis (the thesis arms) is raised to 1e-12 kg m^2: it
    changes the dynamics by that much, and MuJoCo needs positive principal moments.
    """
    if element is None:
        return
    xx, xy, xz, yy, yz, zz = (float(element.get(k, "0")) for k in _INERTIA)
    matrix = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    if np.linalg.eigvalsh(matrix).min() > 0.0:
        return
    for key in ("ixx", "iyy", "izz"):
        element.set(key, repr(float(element.get(key, "0")) + _TINY_INERTIA))


def _lock(joint: ET.Element, value: float) -> None:
    """Make ``joint`` fixed, its child placed where the joint's ``value`` holds it."""
    kind = joint.get("type")
    origin = joint.find("origin")
    if origin is None:
        origin = ET.SubElement(joint, "origin")
    xyz = np.array([float(x) for x in origin.get("xyz", "0 0 0").split()])
    rpy = np.array([float(x) for x in origin.get("rpy", "0 0 0").split()])
    axis_el = joint.find("axis")
    axis = np.array(
        [float(x) for x in (axis_el.get("xyz") if axis_el is not None else "1 0 0").split()]
    )
    R = pin.rpy.rpyToMatrix(*rpy)
    if kind == "prismatic":
        xyz = xyz + R @ (axis * value)
    elif kind in ("revolute", "continuous"):
        rpy = pin.rpy.matrixToRpy(R @ pin.exp3(axis * value))
    joint.set("type", "fixed")
    origin.set("xyz", " ".join(repr(float(x)) for x in xyz))
    origin.set("rpy", " ".join(repr(float(x)) for x in rpy))
    for tag in ("axis", "limit", "safety_controller", "calibration"):
        for element in joint.findall(tag):
            joint.remove(element)
