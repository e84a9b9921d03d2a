"""``robots.load``: the thesis arms shipped with armguard, example-robot-data arms, any URDF.

The catalogue is data: one :class:`RobotEntry` per name, saying where the model comes from, its
tool frame, gravity, motor inertia and the joints locked out of it. Everything loads offline:
the thesis arms from the URDFs in this package, the others from the installed
``example-robot-data`` package.
"""

from __future__ import annotations

import contextlib
import functools
import io
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from robots import analytic
from robots.errors import ModelError, UnknownFrame, UnknownRobot
from robots.robot import Robot

__all__ = ["RobotEntry", "available", "entry", "from_urdf", "load"]

_HERE = Path(__file__).resolve().parent
G0 = 9.81  # m/s^2


@dataclass(frozen=True)
class RobotEntry:
    """How to build one named robot.

    Attributes:
        name: The name :func:`load` takes.
        ee_frame: The tool frame.
        description: One line for listings.
        urdf: A URDF shipped in this package (path relative to ``robots/``), or None.
        erd_name: The example-robot-data name, or None.
        erd_loader: An example-robot-data loader class to use instead of the name's (its
            ``ROBOTS`` table maps ``"ur3"`` to the UR5 loader).
        gravity: Gravity vector in the world frame (m/s^2), shape (3,).
        armature: Motor inertia per joint (kg m^2), or None to keep the model's.
        locked_joints: Joints removed from the model, held at their home value.
        closed_form: Name of the matching closed form in :mod:`robots.analytic`, or None.
    """

    name: str
    ee_frame: str
    description: str
    urdf: str | None = None
    erd_name: str | None = None
    erd_loader: str | None = None
    gravity: tuple[float, float, float] = (0.0, 0.0, -G0)
    armature: tuple[float, ...] | None = None
    locked_joints: tuple[str, ...] = ()
    closed_form: str | None = None


def _erd(
    name: str, ee: str, what: str, locked: tuple[str, ...] = (), loader: str | None = None
) -> RobotEntry:
    return RobotEntry(name, ee, what, erd_name=name, erd_loader=loader, locked_joints=locked)


_PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")

_CATALOGUE: dict[str, RobotEntry] = {
    e.name: e
    for e in (
        RobotEntry(
            "planar_2link",
            "tool",
            "thesis 2-link planar arm: 1 m links, 1 kg, x-y plane, gravity -y",
            urdf="planar_2link/planar_2link.urdf",
            gravity=(0.0, -G0, 0.0),
            closed_form="planar_2link",
        ),
        RobotEntry(
            "crs_3dof",
            "tool",
            "thesis CRS-like arm: waist, shoulder, elbow; 10 in links, 1 kg, gravity -z",
            urdf="crs_3dof/crs_3dof.urdf",
            armature=(200e-6, 200e-6, 200e-6),
            closed_form="crs_3dof",
        ),
        _erd("ur3", "tool0", "Universal Robots UR3, 6 DOF", loader="UR3Loader"),
        _erd("ur3_limited", "tool0", "UR3 with joint limits of +-pi"),
        _erd("ur5", "tool0", "Universal Robots UR5, 6 DOF"),
        _erd("ur5_limited", "tool0", "UR5 with joint limits of +-pi"),
        _erd("ur5_gripper", "tool0", "UR5 with a gripper visual"),
        _erd("ur10", "tool0", "Universal Robots UR10, 6 DOF"),
        _erd("ur10_limited", "tool0", "UR10 with joint limits of +-pi"),
        _erd(
            "panda", "panda_hand_tcp", "Franka Emika Panda, 7 DOF, fingers locked", _PANDA_FINGERS
        ),
        _erd("xarm7", "link_eef", "UFACTORY xArm7, 7 DOF"),
        _erd("kinova", "j2s6s200_link_6", "Kinova Jaco2 j2s6s200, 6 DOF (continuous joints)"),
        _erd("z1", "link06", "Unitree Z1, 6 DOF, gripper locked", ("jointGripper",)),
        _erd(
            "talos_arm",
            "arm_left_7_link",
            "TALOS left arm, 7 DOF, gripper locked",
            ("gripper_left_joint",),
        ),
        _erd("bravo7_no_ee", "end_effector_ball", "Blueprint Lab Bravo 7, 6 DOF"),
        _erd("double_pendulum", "link2", "double pendulum, 2 DOF"),
        _erd("double_pendulum_continuous", "link2", "double pendulum, continuous joints"),
        _erd("double_pendulum_simple", "link3", "double pendulum, simple geometry"),
        _erd("asr_twodof", "Tip", "ASR planar 2-DOF arm"),
        _erd("finger_edu", "finger_tip_link", "TriFinger EDU finger, 3 DOF"),
    )
}


def available() -> list[str]:
    """Names :func:`load` accepts (a path to a ``.urdf`` file works too)."""
    return list(_CATALOGUE)


def entry(name: str) -> RobotEntry:
    """The catalogue entry of ``name``; raises :class:`UnknownRobot` listing the valid names."""
    try:
        return _CATALOGUE[name]
    except (KeyError, TypeError):
        raise UnknownRobot(str(name), available()) from None


def load(name: str | os.PathLike, *, ee_frame: str | None = None) -> Robot:
    """Load a robot by catalogue name (:func:`available`) or from a ``.urdf`` path.

    Args:
        name: ``"planar_2link"``, ``"crs_3dof"``, an example-robot-data arm such as ``"ur5"`` or
            ``"panda"`` (fingers locked), or the path of a URDF file.
        ee_frame: Override the tool frame (default: the catalogue's; for a URDF path, its last
            link).

    Returns:
        A fresh :class:`Robot` (its own model and data).

    Raises:
        UnknownRobot: ``name`` is neither in the catalogue nor a ``.urdf`` path.
        ModelError: the URDF is missing, not XML, or has no movable joint.
        UnknownFrame: ``ee_frame`` is not a frame of the model.
    """
    if isinstance(name, os.PathLike) or (isinstance(name, str) and name.endswith(".urdf")):
        return from_urdf(name, ee_frame=ee_frame)
    e = entry(name)  # type: ignore[arg-type]
    if e.urdf is not None:
        robot = from_urdf(
            _HERE / e.urdf, ee_frame=ee_frame or e.ee_frame, gravity=e.gravity, name=e.name
        )
        robot.source = "armguard"
    else:
        robot = _load_erd(e, ee_frame or e.ee_frame)
    if e.armature is not None:
        robot.model.armature = np.asarray(e.armature, dtype=float)
        robot.data = robot.model.createData()
    if e.closed_form is not None and ee_frame in (None, e.ee_frame):
        robot.analytic = getattr(analytic, e.closed_form)
    return robot


def from_urdf(
    path: str | os.PathLike,
    *,
    ee_frame: str | None = None,
    gravity: tuple[float, float, float] = (0.0, 0.0, -G0),
    package_dirs: list[str] | None = None,
    name: str | None = None,
) -> Robot:
    """Build a :class:`Robot` from a URDF file (fixed base).

    Args:
        path: The ``.urdf`` file.
        ee_frame: Tool frame (default: the last link of the file).
        gravity: Gravity in the world frame (m/s^2), shape (3,).
        package_dirs: Where ``package://`` mesh paths resolve (default: the file's folder and
            its parents).
        name: The robot's name (default: the file's stem).

    Raises:
        ModelError: the file is missing, not XML, not a URDF Pinocchio can read, or has no
            movable joint.
        UnknownFrame: ``ee_frame`` is not in the model.
    """
    path = Path(path)
    if not path.is_file():
        raise ModelError(str(path), "no such file")
    try:
        ET.parse(path)
    except ET.ParseError as exc:
        raise ModelError(str(path), f"not well-formed XML ({exc})") from None
    dirs = package_dirs if package_dirs is not None else [str(p) for p in path.parents[:3]]
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            model, collision, visual = pin.buildModelsFromUrdf(str(path), dirs)
    except (ValueError, RuntimeError, OSError) as exc:
        raise ModelError(str(path), f"Pinocchio cannot read it ({exc})") from None
    if model.nv == 0:
        raise ModelError(str(path), "the model has no movable joint")
    model.gravity.linear = np.asarray(gravity, dtype=float)
    if ee_frame is None:
        bodies = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
        ee_frame = bodies[-1]
    return Robot(
        model,
        name=name or path.stem,
        ee_frame=ee_frame,
        visual_model=visual,
        collision_model=collision,
        q0=pin.neutral(model),
        urdf_path=str(path),
        source="urdf",
    )


@functools.cache
def _erd_parsed(loader: str | None, erd_name: str) -> tuple:
    """An example-robot-data arm as parsed, once a process (its meshes take 0.5 s to read).

    Returns ``(model, visual, collision, q0, urdf)``; callers take copies (:func:`_erd_copy`).
    """
    import example_robot_data  # deferred: it is slow to import
    from example_robot_data import robots_loader

    with contextlib.redirect_stdout(io.StringIO()):
        if loader is not None:
            loaded = getattr(robots_loader, loader)().robot
        else:
            loaded = example_robot_data.load(erd_name)
    q0, urdf = np.array(loaded.q0), getattr(loaded, "urdf", None)
    return loaded.model, loaded.visual_model, loaded.collision_model, q0, urdf


def _erd_copy(e: RobotEntry) -> tuple:
    """A fresh copy of the parsed arm: its own model, geometry models (meshes cloned) and q0."""
    model, visual, collision, q0, urdf = _erd_parsed(e.erd_loader, e.erd_name)
    return model.copy(), visual.clone(), collision.clone(), q0.copy(), urdf


def _load_erd(e: RobotEntry, ee_frame: str) -> Robot:
    model, visual, collision, q0, urdf = _erd_copy(e)
    original = model
    if e.locked_joints:
        missing = [j for j in e.locked_joints if not model.existJointName(j)]
        if missing:
            raise UnknownFrame(missing[0], e.name, list(model.names))
        ids = [model.getJointId(j) for j in e.locked_joints]
        locked = {model.names[j]: float(q0[model.joints[j].idx_q]) for j in ids}
        model, (visual, collision) = pin.buildReducedModel(model, [visual, collision], ids, q0)
        keep = [
            i
            for jid in range(1, len(original.joints))
            if jid not in ids
            for i in range(
                original.joints[jid].idx_q, original.joints[jid].idx_q + original.joints[jid].nq
            )
        ]
        q0 = q0[keep]
    else:
        locked = {}
    model.gravity.linear = np.asarray(e.gravity, dtype=float)
    return Robot(
        model,
        name=e.name,
        ee_frame=ee_frame,
        visual_model=visual,
        collision_model=collision,
        q0=q0,
        urdf_path=urdf,
        source="example-robot-data",
        locked_joints=locked,
    )
