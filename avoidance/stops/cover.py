"""A capsule as the points a stop checks: its axis covered by spheres of its radius.

The stops (:mod:`avoidance.stops.verifier`) check points. :func:`capsule_cover` turns each
link capsule (:class:`~avoidance.collision.LinkCapsule`) into spheres of its radius centred on
its axis, at most ``spacing`` apart, both ends included, blended from two frames at the axis's
ends. Each sphere lies inside the capsule, so a capsule that keeps a clearance keeps it at
every sphere too: a cover never rejects a stop the capsule would pass. The other way round, a
point of the axis is within ``spacing / 2`` of a sphere's centre, so the capsule's clearance
is at least the spheres' less ``spacing / 2``; against a wall it is exact (a capsule's
distance to a plane is lowest at an end of its axis).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin

__all__ = ["Cover", "capsule_cover"]


class Cover(NamedTuple):
    """The checked points and the capsules' spheres, as a :class:`StopVerifier` takes them.

    Attributes:
        model: A copy of the model with a frame at each capsule axis's ends.
        frame_ids: The points' frames, then the axes' ends, (f,).
        blend: Every checked place from the frames (m, f): the points, then the spheres
            (None: the frames are the places).
        radii: Their radii (m), (m,).
        error: How much nearer than its spheres a capsule may come to a solid (m): half the
            largest gap between two spheres' centres (0 for walls).
    """

    model: pin.Model
    frame_ids: list[int]
    blend: np.ndarray | None
    radii: np.ndarray
    error: float


def capsule_cover(
    model: pin.Model,
    point_frames: Sequence[int],
    point_radii: np.ndarray,
    capsules: Sequence,
    spacing: float,
) -> Cover:
    """The checked points and every moving capsule's spheres (the module docstring).

    Args:
        model: The model the points' frames belong to (copied, not changed).
        point_frames: The checked points' frames, (p,).
        point_radii: Their radii (m), (p,).
        capsules: The link capsules (``joint``, ``a``, ``b`` in the joint's frame, ``radius``);
            those fixed to the base (joint 0) are left out.
        spacing: The largest distance between two spheres' centres on an axis (m, > 0).
    """
    model = pin.Model(model)
    frame_ids = list(point_frames)
    radii = [float(r) for r in point_radii]
    ends: list[tuple[int, int, int]] = []  # (first end's column, second's, spheres)
    error = 0.0
    for c, capsule in enumerate(capsules):
        if capsule.joint == 0:
            continue
        columns = []
        for e, end in enumerate((capsule.a, capsule.b)):
            placement = pin.SE3(np.eye(3), np.asarray(end, dtype=float))
            frame = pin.Frame(
                f"armguard_capsule_{c}_{e}", int(capsule.joint), placement, pin.FrameType.OP_FRAME
            )
            frame_ids.append(model.addFrame(frame))
            columns.append(len(frame_ids) - 1)
        count = max(2, int(np.ceil(capsule.length / spacing)) + 1)
        ends.append((columns[0], columns[1], count))
        radii += [float(capsule.radius)] * count
        error = max(error, 0.5 * capsule.length / (count - 1))
    blend = np.zeros((len(radii), len(frame_ids)))
    for k in range(len(point_frames)):
        blend[k, k] = 1.0
    row = len(point_frames)
    for first, second, count in ends:
        for u in np.linspace(0.0, 1.0, count):
            blend[row, first], blend[row, second] = 1.0 - u, u
            row += 1
    return Cover(model, frame_ids, blend, np.array(radii), error)
