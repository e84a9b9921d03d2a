r"""How far a point can curve off a chord: bounds from the kinematic chain, once per model.

A point :math:`p(q)` carried by revolute joints moves with :math:`\partial p/\partial q_a =
\omega_a \times (p - o_a)`, so :math:`|\partial p/\partial q_a| \le R_a`, the largest distance
from joint :math:`a`'s axis to the point in any configuration (bounded by the lengths of the
links between them: :func:`lever_bounds`). Differentiating once more, for joints :math:`a` and
:math:`b` of the point's chain, :math:`|\partial^2 p/\partial q_a \partial q_b| \le
R_{\max(a, b)}`, the lever of the joint further down the chain (the vector the derivative turns
is the lower joint's). Along a joint path :math:`q(\sigma)` the point's second derivative is
then bounded by

.. math::
    |p''| \le \sum_a R_a |q''_a| + \sum_{a, b} R_{\max(a, b)} |q'_a| |q'_b|,

(:func:`curvature_bound`), and on an interval of length :math:`h` the point stays within
:math:`h^2 |p''|_{max} / 8` of the chord between its ends. A prismatic joint's lever is 1 (its
axis is a unit vector) and its travel lengthens the levers of the joints above it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from numba import njit

from robots.errors import InvalidParameter

__all__ = ["curvature_bound", "lever_bounds"]

_REVOLUTE = ("JointModelR", "JointModelRevoluteUnaligned", "JointModelRUB")
_PRISMATIC = ("JointModelP", "JointModelPrismaticUnaligned")


def _kind(joint: pin.JointModel) -> str:
    name = joint.shortname()
    if name.startswith(_REVOLUTE):
        return "revolute"
    if name.startswith(_PRISMATIC):
        return "prismatic"
    raise InvalidParameter(
        "robot", name, "a chain of revolute and prismatic joints (the verified stop's bounds)"
    )


def lever_bounds(
    model: pin.Model, frame_ids: Sequence[int], radii: Sequence[float] | None = None
) -> np.ndarray:
    """``R[k, c]`` (m, or 1 for a prismatic joint): joint column ``c``'s lever on frame ``k``.

    The distance from the joint's axis to the frame's origin, in any configuration, is at most
    the sum of the link lengths between them (and of the travels of the prismatic joints among
    them); 0 where the joint does not move the frame. With ``radii`` (m, one a frame), the
    lever on every point of a ball of that radius about the frame's origin. Shape
    (len(frame_ids), nv).

    Raises:
        InvalidParameter: a joint in a frame's chain is neither revolute nor prismatic.
    """
    out = np.zeros((len(frame_ids), model.nv))
    travel = np.maximum(np.abs(model.lowerPositionLimit), np.abs(model.upperPositionLimit))
    for k, fid in enumerate(frame_ids):
        frame = model.frames[fid]
        reach = float(np.linalg.norm(frame.placement.translation))
        reach += 0.0 if radii is None else float(radii[k])
        j = frame.parentJoint
        while j > 0:
            joint = model.joints[j]
            if _kind(joint) == "prismatic":
                out[k, joint.idx_v] = 1.0
                reach += float(travel[joint.idx_q]) if np.isfinite(travel[joint.idx_q]) else 0.0
            else:
                out[k, joint.idx_v] = reach
            reach += float(np.linalg.norm(model.jointPlacements[j].translation))
            j = model.parents[j]
    return out


@njit(cache=True, nogil=True)
def curvature_bound(R, qd, qdd):
    """A bound (m per unit parameter^2) on ``|p''|`` where ``|q'| <= qd`` and ``|q''| <= qdd``.

    ``R`` (nv,): one frame's levers (:func:`lever_bounds`), its joints in chain order (a
    joint's column after its parent's, as Pinocchio numbers them); ``qd``, ``qdd`` (nv,): bounds
    on the path's first and second derivatives' magnitudes.
    """
    n = R.shape[0]
    total = 0.0
    for a in range(n):
        if R[a] == 0.0:
            continue
        total += R[a] * qdd[a]
        inner = 0.0
        for b in range(a + 1):
            inner += qd[b]
        total += R[a] * qd[a] * (2.0 * inner - qd[a])  # pairs (a, b<=a) and (b<a, a)
    return total
