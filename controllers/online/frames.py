"""The single-step form's points as frames: one Pinocchio pass gives every point's terms.

:class:`PointFrames` turns every checked point into a frame of a private copy of the model (a
point with an offset becomes a new frame on its parent joint), resolves the ids once, and knows
which joint columns move each frame (its support). Every tick :meth:`PointFrames.update` runs
one Pinocchio pass (``computeJointJacobiansTimeVariation``, frame placements) and the compiled
:func:`~controllers.online.single_step.kernels.frame_terms`, which gives every frame's position,
velocity, LOCAL_WORLD_ALIGNED Jacobian and classical acceleration at zero joint acceleration from
the world joint Jacobian and its time derivative. Frame 0 is the tool.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from avoidance.geometry import Point, tool_point
from robots.robot import Robot

__all__ = ["PointFrames"]


class PointFrames:
    """The tool and the checked points as frames of a private model copy.

    Args:
        robot: The arm.
        points: The checked points.

    Attributes:
        model: The model copy (with the points' frames).
        data: Its data.
        frame_ids: The distinct frames, the tool's first.
        point_frames: For each point, its row in :attr:`frame_ids`, (m,).
        radii: The points' radii (m), (m,).
        support: ``support[k, c]`` is 1 where joint column ``c`` moves frame ``k``.
        P: The frames' positions (m), (k, 3), after :meth:`update`.
        Pd: Their velocities (m/s), (k, 3).
        Jp: Their translational Jacobians in world axes (m/rad), (k, 3, nv).
        B: Their accelerations at zero joint acceleration (m/s^2), (k, 3).
    """

    def __init__(self, robot: Robot, points: Sequence[Point]) -> None:
        model = pin.Model(robot.model)
        ids: dict[tuple, int] = {}

        def frame_of(p: Point) -> int:
            key = (p.frame, p.offset)
            if key not in ids:
                parent = model.getFrameId(p.frame)
                if not any(p.offset):
                    ids[key] = parent
                else:
                    f = model.frames[parent]
                    placement = f.placement * pin.SE3(np.eye(3), np.array(p.offset))
                    name = f"armguard_point_{len(ids)}"
                    frame = pin.Frame(name, f.parentJoint, placement, pin.FrameType.OP_FRAME)
                    ids[key] = model.addFrame(frame)
            return ids[key]

        for p in points:
            robot.frame_id(p.frame)  # UnknownFrame, named, for a bad frame
        tool = frame_of(tool_point(robot))
        per_point = [frame_of(p) for p in points]
        self.model, self.data = model, model.createData()
        self.frame_ids = list(dict.fromkeys([tool, *per_point]))  # unique, tool first
        self.point_frames = np.array([self.frame_ids.index(f) for f in per_point], dtype=np.int64)
        self.radii = np.array([p.radius for p in points], dtype=float)
        k, n = len(self.frame_ids), robot.nv
        self.support = np.zeros((k, n), dtype=np.uint8)
        for row, fid in enumerate(self.frame_ids):
            for j in model.supports[model.frames[fid].parentJoint].tolist()[1:]:
                joint = model.joints[j]
                self.support[row, joint.idx_v : joint.idx_v + joint.nv] = 1
        self.P, self.Pd, self.B = np.zeros((k, 3)), np.zeros((k, 3)), np.zeros((k, 3))
        self.Jp = np.zeros((k, 3, n))
        self._oMf = self.data.oMf

    def update(self, q: np.ndarray, v: np.ndarray, kernels) -> None:
        """One Pinocchio pass and every frame's terms (``kernels``: the compiled module)."""
        model, data, P = self.model, self.data, self.P
        self.q, self.v = q, v  # the state of the last update
        pin.computeJointJacobiansTimeVariation(model, data, q, v)  # kinematics, J, dJ
        pin.updateFramePlacements(model, data)
        oMf = self._oMf
        for k, fid in enumerate(self.frame_ids):
            P[k] = oMf[fid].translation
        kernels.frame_terms(data.J, data.dJ, v, P, self.support, self.Jp, self.B, self.Pd)
