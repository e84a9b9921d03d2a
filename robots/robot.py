"""``Robot``: a fixed-base arm on Pinocchio, with its tool frame and the quantities users ask for.

The methods here are conveniences for scripts, tests and planners: each call validates its input,
runs the Pinocchio algorithm it names on the robot's own ``data`` and returns a fresh array. The
control tick does not go through them; it keeps its own ``pinocchio.Data`` and buffers.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from robots.analytic import CrsThreeDof, PlanarTwoLink
from robots.errors import InvalidParameter, ModelError, UnknownFrame
from robots.validate import as_vector

__all__ = ["Robot"]

_REFERENCE_FRAMES = {
    "world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
    "local": pin.ReferenceFrame.LOCAL,
    "world": pin.ReferenceFrame.WORLD,
}


class Robot:
    """A fixed-base arm: a Pinocchio model, its geometry and its tool frame.

    Build one with :func:`robots.load`. Positions are in the world frame (m), angles in rad,
    torques in N m. ``q`` has shape (nq,), ``v``, ``a`` and ``tau`` have shape (nv,); nq > nv
    for models with continuous joints stored as (cos, sin).

    Attributes:
        name: The robot's name (as given to :func:`robots.load`).
        model: The Pinocchio model (gravity and armature set).
        data: A Pinocchio data for ``model``, used by this object's methods.
        visual_model: Visual geometry (``pinocchio.GeometryModel``), or None.
        collision_model: Collision geometry (``pinocchio.GeometryModel``), or None.
        ee_frame: Name of the tool frame.
        ee_frame_id: Its index in ``model.frames``.
        q0: The home configuration, shape (nq,) (the thesis arms: q = 0, stretched).
        urdf_path: The URDF the model was built from, or None.
        source: Where the model comes from (``"armguard"``, ``"example-robot-data"``, ``"urdf"``).
        locked_joints: The URDF's joints locked out of the model, name to the value each is held
            at (rad or m), e.g. the Panda's fingers.
        analytic: The closed-form model of :mod:`robots.analytic` that this robot is (the two
            thesis arms, with their own tool frame), used for analytic IK; else None.
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        name: str,
        ee_frame: str,
        visual_model: pin.GeometryModel | None = None,
        collision_model: pin.GeometryModel | None = None,
        q0: Any = None,
        urdf_path: str | None = None,
        source: str = "urdf",
        locked_joints: dict[str, float] | None = None,
    ) -> None:
        if model.njoints < 2 or model.nv == 0:
            raise ModelError(urdf_path or name, "the model has no movable joint")
        self.name = name
        self.model = model
        self.data = model.createData()
        self.visual_model = visual_model
        self.collision_model = collision_model
        self.urdf_path = urdf_path
        self.source = source
        self.locked_joints = dict(locked_joints or {})
        self.analytic: PlanarTwoLink | CrsThreeDof | None = None
        self.ee_frame = ee_frame
        self.ee_frame_id = self.frame_id(ee_frame)
        self.q0 = pin.neutral(model) if q0 is None else self.check_configuration(q0, "q0")

    def __repr__(self) -> str:
        return (
            f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, ee_frame={self.ee_frame!r}, "
            f"source={self.source!r})"
        )

    # ------------------------------------------------------------------- sizes
    @property
    def nq(self) -> int:
        """Size of a configuration vector."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Number of degrees of freedom (size of v, a, tau)."""
        return self.model.nv

    @property
    def joint_names(self) -> list[str]:
        """Names of the movable joints, in model order."""
        return list(self.model.names)[1:]

    @property
    def frame_names(self) -> list[str]:
        """Names of every frame of the model."""
        return [frame.name for frame in self.model.frames]

    # ------------------------------------------------------------------ limits
    @property
    def lower_position_limit(self) -> np.ndarray:
        """Lower joint position limits, shape (nq,) (rad or m)."""
        return np.array(self.model.lowerPositionLimit)

    @property
    def upper_position_limit(self) -> np.ndarray:
        """Upper joint position limits, shape (nq,) (rad or m)."""
        return np.array(self.model.upperPositionLimit)

    @property
    def velocity_limit(self) -> np.ndarray:
        """Joint speed limits, shape (nv,) (rad/s)."""
        return np.array(self.model.velocityLimit)

    @property
    def effort_limit(self) -> np.ndarray:
        """Joint torque limits, shape (nv,) (N m)."""
        return np.array(self.model.effortLimit)

    # ------------------------------------------------------------- validation
    def frame_id(self, frame: str) -> int:
        """Index of a frame by name; raises :class:`UnknownFrame` listing the valid names."""
        if not isinstance(frame, str) or not self.model.existFrame(frame):
            raise UnknownFrame(str(frame), self.name, self.frame_names)
        return int(self.model.getFrameId(frame))

    def check_configuration(self, q: Any, name: str = "q") -> np.ndarray:
        """``q`` as a finite float array of shape (nq,), or :class:`InvalidParameter`."""
        return as_vector(name, q, self.nq)

    def check_velocity(self, v: Any, name: str = "v") -> np.ndarray:
        """``v`` (or ``a``, ``tau``) as a finite float array of shape (nv,)."""
        return as_vector(name, v, self.nv)

    # ----------------------------------------------------------- configurations
    def neutral(self) -> np.ndarray:
        """Pinocchio's neutral configuration, shape (nq,)."""
        return pin.neutral(self.model)

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration drawn uniformly within the joint limits, from a seeded ``rng``.

        Revolute joints with infinite or wider-than-a-turn limits are drawn in [-pi, pi];
        continuous joints (stored as cos, sin) get a uniform angle.
        """
        q = self.neutral()
        lower, upper = self.model.lowerPositionLimit, self.model.upperPositionLimit
        for joint in self.model.joints[1:]:
            i, nq, nv = joint.idx_q, joint.nq, joint.nv
            if nq == 2 and nv == 1:  # continuous joint, (cos, sin)
                angle = rng.uniform(-np.pi, np.pi)
                q[i : i + 2] = np.cos(angle), np.sin(angle)
            elif nq == nv:
                lo = np.maximum(lower[i : i + nq], -np.pi)
                hi = np.minimum(upper[i : i + nq], np.pi)
                q[i : i + nq] = rng.uniform(lo, np.maximum(lo, hi))
            else:
                raise InvalidParameter(
                    "model", self.name, "a fixed-base arm with 1-DOF joints (no free flyer)"
                )
        return q

    def integrate(self, q: Any, v: Any, dt: float = 1.0) -> np.ndarray:
        """The configuration reached from ``q`` moving at ``v`` for ``dt`` s, shape (nq,)."""
        q = self.check_configuration(q)
        v = self.check_velocity(v)
        return pin.integrate(self.model, q, v * float(dt))

    def difference(self, q0: Any, q1: Any) -> np.ndarray:
        """The velocity that moves ``q0`` to ``q1`` in 1 s, shape (nv,)."""
        return pin.difference(
            self.model, self.check_configuration(q0, "q0"), self.check_configuration(q1, "q1")
        )

    # --------------------------------------------------------------- kinematics
    def frame_placement(self, q: Any, frame: str | int) -> pin.SE3:
        """Placement of ``frame`` in the world (a copy)."""
        fid = frame if isinstance(frame, int) else self.frame_id(frame)
        pin.framesForwardKinematics(self.model, self.data, self.check_configuration(q))
        return pin.SE3(self.data.oMf[fid])

    def frame_position(self, q: Any, frame: str | int) -> np.ndarray:
        """Origin of ``frame`` in the world (m), shape (3,)."""
        fid = frame if isinstance(frame, int) else self.frame_id(frame)
        q = self.check_configuration(q)
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, fid).translation.copy()

    def frame_jacobian(
        self, q: Any, frame: str | int, reference: str = "world_aligned"
    ) -> np.ndarray:
        """Spatial Jacobian of ``frame``, shape (6, nv): rows (linear, angular).

        Args:
            q: Configuration, shape (nq,).
            frame: Frame name or index.
            reference: ``"world_aligned"`` (velocity of the frame origin in world axes),
                ``"local"`` (in the frame's own axes) or ``"world"`` (Pinocchio's spatial WORLD).
        """
        if reference not in _REFERENCE_FRAMES:
            raise InvalidParameter("reference", reference, "'world_aligned', 'local' or 'world'")
        fid = frame if isinstance(frame, int) else self.frame_id(frame)
        q = self.check_configuration(q)
        return pin.computeFrameJacobian(
            self.model, self.data, q, fid, _REFERENCE_FRAMES[reference]
        ).copy()

    def ee_position(self, q: Any) -> np.ndarray:
        """Tool-frame origin in the world (m), shape (3,)."""
        return self.frame_position(q, self.ee_frame_id)

    def ee_jacobian(self, q: Any) -> np.ndarray:
        """Translational Jacobian of the tool point in world axes, (3, nv): ``p_dot = J v``."""
        return self.frame_jacobian(q, self.ee_frame_id)[:3]

    def ee_bias_acceleration(self, q: Any, v: Any) -> np.ndarray:
        """Tool-point acceleration at zero joint acceleration, ``J_dot v`` (m/s^2), shape (3,).

        It is the classical (not spatial) acceleration of the tool origin in world axes, so that
        ``p_ddot = J a + J_dot v``.
        """
        q = self.check_configuration(q)
        v = self.check_velocity(v)
        pin.forwardKinematics(self.model, self.data, q, v, np.zeros(self.nv))
        acc = pin.getFrameClassicalAcceleration(
            self.model, self.data, self.ee_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return acc.linear.copy()

    # ----------------------------------------------------------------- dynamics
    def inverse_dynamics(self, q: Any, v: Any, a: Any) -> np.ndarray:
        """Joint torques for acceleration ``a`` (RNEA; armature included), shape (nv,) (N m)."""
        q = self.check_configuration(q)
        v, a = self.check_velocity(v), self.check_velocity(a, "a")
        return pin.rnea(self.model, self.data, q, v, a).copy()

    def forward_dynamics(self, q: Any, v: Any, tau: Any) -> np.ndarray:
        """Joint accelerations under torques ``tau`` (ABA), shape (nv,) (rad/s^2)."""
        q = self.check_configuration(q)
        v, tau = self.check_velocity(v), self.check_velocity(tau, "tau")
        return pin.aba(self.model, self.data, q, v, tau).copy()

    def mass_matrix(self, q: Any) -> np.ndarray:
        """Joint-space inertia matrix M(q) (CRBA, symmetric, armature included), (nv, nv)."""
        M = pin.crba(self.model, self.data, self.check_configuration(q))
        return np.triu(M) + np.triu(M, 1).T  # full symmetric whatever the Pinocchio version

    def gravity(self, q: Any) -> np.ndarray:
        """Generalized gravity torques G(q), shape (nv,) (N m)."""
        return pin.computeGeneralizedGravity(
            self.model, self.data, self.check_configuration(q)
        ).copy()

    def nonlinear_effects(self, q: Any, v: Any) -> np.ndarray:
        """Coriolis, centrifugal and gravity torques ``C(q, v) v + G(q)``, shape (nv,) (N m)."""
        q, v = self.check_configuration(q), self.check_velocity(v)
        return pin.nonLinearEffects(self.model, self.data, q, v).copy()
