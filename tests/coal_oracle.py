"""An oracle for the collision geometry: Pinocchio's own ``computeDistances`` over the URDF's
collision geometry against solids added to the geometry model as coal shapes (boxes and
capsules), from recorded joint positions."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

from avoidance import Capsule


def _coal(solid):
    """The solid as a coal shape and its placement at ``t`` (boxes and capsules).

    A moving solid is placed where :meth:`~avoidance.convex_solid.ConvexSolid.still_at` puts it
    (its shape's own arguments at ``t``: ``tests/test_turns.py`` checks them against the
    solid's distance).
    """
    if isinstance(solid, Capsule):

        def capsule_at(t):
            still = solid.still_at(t)
            u = still.axis
            x = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
            R = np.column_stack([x / np.linalg.norm(x), np.cross(u, x / np.linalg.norm(x)), u])
            return pin.SE3(R, still.center)

        return coal.Capsule(solid.radius, 2 * solid.half_length), capsule_at

    def box_at(t):
        still = solid.still_at(t)
        return pin.SE3(np.asarray(still.rotation), still.center)

    return coal.Box(*(2 * solid.half_extents)), box_at


def solid_distances(robot, solids, q_rows, times) -> np.ndarray:
    """Per recorded state, the smallest distance (m) of any URDF collision geometry of a moving
    link to any of ``solids``, from Pinocchio's computeDistances."""
    gm = robot.collision_model.copy()
    gm.removeAllCollisionPairs()  # the model's own (self-collision) pairs are not asked here
    added = []
    for solid in solids:
        shape, placed = _coal(solid)
        index = gm.addGeometryObject(pin.GeometryObject(solid.name, 0, placed(0.0), shape))
        added.append((index, placed))
    for g in range(len(gm.geometryObjects) - len(added)):
        if gm.geometryObjects[g].parentJoint != 0:
            for index, _ in added:
                gm.addCollisionPair(pin.CollisionPair(g, index))
    data = robot.model.createData()
    out = []
    for q, t in zip(q_rows, times, strict=True):
        for index, placed in added:
            gm.geometryObjects[index].placement = placed(t)
        gdata = gm.createData()
        pin.computeDistances(robot.model, data, gm, gdata, q)
        out.append(min(r.min_distance for r in gdata.distanceResults))
    return np.array(out)
