"""Where a stop's checked points are: frames of the model, or points blended from two of them.

A stop checks points (:mod:`avoidance.stops.verifier`): the controller's checked points, each
a frame of the model, and a link capsule's spheres, each blended from the two frames at its
axis's ends (:mod:`avoidance.stops.cover`). :class:`CheckedPlaces` finds them all in the world
at a configuration, and bounds how far each is from every joint's axis (its levers, for the
clearance's bound between two samples).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from avoidance.stops.field_kernels import body_points
from avoidance.stops.levers import lever_bounds
from robots.errors import InvalidParameter

__all__ = ["CheckedPlaces", "blended_levers"]


class CheckedPlaces:
    """The checked points of one model, placed at a configuration.

    Args:
        model: The model (the points as its frames).
        frame_ids: The frames, (f,).
        blend: Points blended from the frames, ``P = blend @ frames`` (m, f), each on the
            segment between two frames of one body (a capsule's axis); None: the frames.
        data: The ``pinocchio.Data`` its kinematics run on (default its own).

    Attributes:
        count: How many points are checked: the frames', or the blend's rows.
        levers: Each point's lever bounds (m), (count, nv).

    Raises:
        InvalidParameter: a point blends frames of two joints.
    """

    def __init__(
        self,
        model: pin.Model,
        frame_ids: Sequence[int],
        blend: np.ndarray | None = None,
        data: pin.Data | None = None,
    ) -> None:
        self.model, self.data = model, model.createData() if data is None else data
        self.frame_ids = list(frame_ids)
        self.blend = None if blend is None else np.ascontiguousarray(blend, dtype=float)
        self.levers = blended_levers(lever_bounds(model, self.frame_ids), self.blend)
        self.count = len(self.frame_ids) if blend is None else len(self.blend)
        self._groups = None if blend is None else _body_groups(model, self.frame_ids, self.blend)

    def positions(self, q: np.ndarray, out: np.ndarray) -> None:
        """The points' places (m) at ``q`` (rad) into ``out`` (count, 3)."""
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q)
        if self._groups is not None:  # blended: each point from its joint's placement
            joints, owner, local, R, t = self._groups
            for i, joint in enumerate(joints):
                placement = data.oMi[joint]
                R[i], t[i] = placement.rotation, placement.translation
            body_points(R, t, owner, local, out)
            return
        for k, fid in enumerate(self.frame_ids):
            out[k] = pin.updateFramePlacement(model, data, fid).translation


def _body_groups(model: pin.Model, frame_ids: list[int], blend: np.ndarray) -> tuple:
    """The blended points by joint: ``(joints, owner, local, R, t)``.

    ``joints`` the distinct joints, ``owner`` (m,) each point's row among them, ``local``
    (m, 3) its place in that joint's frame; ``R`` (j, 3, 3), ``t`` (j, 3): buffers for their
    placements. Every point blends frames of one joint (the ends of a capsule's axis, or a
    point's own frame).

    Raises:
        InvalidParameter: a point blends frames of two joints.
    """
    parent = np.array([model.frames[f].parentJoint for f in frame_ids])
    offsets = np.array([model.frames[f].placement.translation for f in frame_ids])
    owner = np.zeros(len(blend), dtype=np.int64)
    for k, row in enumerate(blend):
        used = set(parent[row != 0.0].tolist())
        if len(used) != 1:
            raise InvalidParameter("blend", k, "each point blended from the frames of one joint")
        owner[k] = used.pop()
    joints = sorted(set(owner.tolist()))
    rows = np.array([joints.index(j) for j in owner], dtype=np.int64)
    R, t = np.zeros((len(joints), 3, 3)), np.zeros((len(joints), 3))
    return [int(j) for j in joints], rows, np.ascontiguousarray(blend @ offsets), R, t


def blended_levers(R: np.ndarray, blend: np.ndarray | None) -> np.ndarray:
    """The levers (m) of points blended from frames: ``blend`` (m, f) of the frames' ``R``.

    A point on the segment between two frames fixed to one body is no farther from a joint's
    axis than the farther of the two (the distance to a line is convex), so its lever is the
    larger of theirs; shape (m, nv). ``blend`` None: the frames' own.
    """
    if blend is None:
        return R
    out = np.zeros((len(blend), R.shape[1]))
    for k, row in enumerate(blend):
        out[k] = R[row != 0.0].max(axis=0)
    return out
