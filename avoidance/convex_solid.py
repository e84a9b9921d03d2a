r"""The convex solid's base: a shape in body axes, placed by a rotation and a centre, moving.

:class:`ConvexSolid` turns a shape's body-axes distance, gradient and Hessian into the world
distance terms of :class:`~avoidance.geometry.Obstacle`; :mod:`avoidance.shapes` holds the shapes
and the formulas.

A solid may translate (``motion``: its centre ``c(t)``) and turn about its centre (``turn``:
:mod:`avoidance.turns`), its axes at ``t`` being ``R(t) = turn(t) @ rotation``, with angular
velocity ``omega`` and acceleration ``alpha`` (world axes). A point ``p`` is ``x = R^T (p - c)``
in body axes; with ``r = p - c`` and ``u = r_dot - omega x r`` (the point's velocity seen from
the solid)::

    x_dot = R^T u,    x_ddot = R^T (r_ddot - alpha x r - omega x r_dot - omega x u),

so that ``d_dot = g . x_dot`` and ``d_ddot = g . x_ddot + x_dot^T H x_dot`` with the body-axes
gradient ``g`` and Hessian ``H`` (tested against finite differences along random motions).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from avoidance.motions import own_rate
from avoidance.obstacle import DistanceTerms, Obstacle, Translation
from avoidance.turns import Rotation
from robots.errors import InvalidParameter
from robots.validate import as_vector

__all__ = ["ConvexSolid"]

_TINY = 1e-12  # m: below this a distance has no direction
_EYE = np.eye(3)


def _rotation(value: Any) -> np.ndarray:
    """A rotation matrix (3, 3), checked orthonormal with determinant +1 (None: identity)."""
    if value is None:
        return _EYE.copy()
    R = np.asarray(value, dtype=float)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise InvalidParameter("rotation", value, "a finite (3, 3) rotation matrix or None")
    if not np.allclose(R @ R.T, _EYE, atol=1e-9) or np.linalg.det(R) < 0.0:
        raise InvalidParameter("rotation", value, "an orthonormal matrix with determinant +1")
    return R


def _outside_hessian(g: np.ndarray, slide: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """``(I - g g^T - Pi) / rho`` per point: ``g`` (N, 3), ``slide`` Pi (N, 3, 3), ``rho`` (N,)."""
    return (_EYE - g[:, :, None] * g[:, None, :] - slide) / rho[:, None, None]


class ConvexSolid(Obstacle):
    """A convex solid: the distance terms of :mod:`avoidance.shapes` from its body-axes form.

    Subclasses give :meth:`body_distance` (distances, gradients and Hessians in body axes).

    Args:
        center: Its centre (m), (3,).
        rotation: Its body axes in world axes, (3, 3); None: the world's.
        motion: ``t -> displacement`` (m, (3,)) of a translating solid; None: it stays.
        motion_rate: ``t -> d displacement / dt`` (m/s, (3,)); default central differences.
        turn: ``t -> rotation`` (3, 3) about the centre, applied after ``rotation``
            (:class:`~avoidance.turns.Spin`, :class:`~avoidance.turns.Swing` or any callable);
            None: it keeps its axes.
        turn_rate: ``t -> omega`` (rad/s, (3,), world axes); default the turn's own or central
            differences (:class:`~avoidance.turns.Rotation`).
        name: A label for tables and plots.
    """

    def __init__(
        self,
        center: Any,
        rotation: Any = None,
        *,
        motion: Callable[[float], Any] | None = None,
        motion_rate: Callable[[float], Any] | None = None,
        turn: Callable[[float], Any] | None = None,
        turn_rate: Callable[[float], Any] | None = None,
        name: str,
    ) -> None:
        self.center = as_vector("center", center, 3)
        self.center.setflags(write=False)
        self.rotation = _rotation(rotation)
        self.rotation.setflags(write=False)
        self.name = str(name)
        self._shape_arguments: dict[str, Any] = {}
        self._time_arguments = dict(
            motion=motion, motion_rate=motion_rate, turn=turn, turn_rate=turn_rate, name=self.name
        )
        self._motion = None
        if motion is not None:
            self._motion = Translation("motion", motion, own_rate(motion, motion_rate))
        elif motion_rate is not None:
            raise InvalidParameter("motion_rate", motion_rate, "None for a solid that stays")
        self._turn = None
        if turn is not None:
            self._turn = Rotation("turn", turn, turn_rate)
        elif turn_rate is not None:
            raise InvalidParameter("turn_rate", turn_rate, "None for a solid that keeps its axes")

    def arguments(self) -> dict[str, Any]:
        """The keyword arguments that rebuild it exactly (``type(s)(**s.arguments())``)."""
        return {**self._shape_arguments, **self._time_arguments}

    #: The keyword arguments that are positions (m): a motion moves them, a turn turns them
    #: about the centre.
    _positions: tuple[str, ...] = ("center",)
    #: The keyword arguments that are directions: a turn turns them.
    _directions: tuple[str, ...] = ()

    def still_at(self, t: float) -> ConvexSolid:
        """See :meth:`~avoidance.geometry.Obstacle.still_at`: placed where it is at ``t``."""
        if not self.moving:
            return self
        centre = self.center_at(t)
        T = _EYE if self._turn is None else self._turn.at(t)
        given = dict(self._shape_arguments)
        for key in self._positions:
            given[key] = centre + (np.asarray(given[key], dtype=float) - self.center) @ T.T
        for key in self._directions:
            given[key] = np.asarray(given[key], dtype=float) @ T.T
        if "rotation" in given:
            given["rotation"] = T @ self.rotation
        return type(self)(**given, name=self.name)

    @property
    def bounding_radius(self) -> float:
        """The radius (m) of a ball about the centre that holds the solid."""
        raise NotImplementedError

    def body_distance(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Distances (m, (N,)), gradients ((N, 3)) and Hessians (1/m, (N, 3, 3)) of points.

        ``x`` (m, (N, 3)) are the points in body axes, the centre at the origin.
        """
        raise NotImplementedError

    @property
    def moving(self) -> bool:
        """Whether the solid translates or turns in time."""
        return self._motion is not None or self._turn is not None

    @property
    def turning(self) -> bool:
        """Whether the solid turns in time."""
        return self._turn is not None

    def rotation_at(self, t: float) -> np.ndarray:
        """Its axes in world axes at time ``t`` (s), (3, 3): ``turn(t) @ rotation``."""
        return self.rotation if self._turn is None else self._turn.at(t) @ self.rotation

    def angular_velocity_at(self, t: float) -> np.ndarray:
        """Angular velocity (rad/s, world axes) at time ``t`` (s), (3,)."""
        return np.zeros(3) if self._turn is None else self._turn.rate(t)

    def angular_acceleration_at(self, t: float) -> np.ndarray:
        """Angular acceleration (rad/s^2, world axes) at time ``t`` (s), (3,)."""
        return np.zeros(3) if self._turn is None else self._turn.acceleration(t)

    def point_motion(self, points: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Velocities (m/s) and accelerations (m/s^2) of material points of the solid.

        ``points`` (m, (N, 3), world) at ``t`` (s); returns two (N, 3) arrays:
        ``c_dot + omega x r`` and ``c_ddot + alpha x r + omega x (omega x r)``, ``r = p - c``.
        """
        v, a = self.velocity_at(t), self.acceleration_at(t)
        if self._turn is None:
            return np.broadcast_to(v, points.shape).copy(), np.broadcast_to(a, points.shape).copy()
        w, alpha = self._turn.rate(t), self._turn.acceleration(t)
        r = points - self.center_at(t)
        spin = np.cross(w, r)
        return v + spin, a + np.cross(alpha, r) + np.cross(w, spin)

    def center_at(self, t: float) -> np.ndarray:
        """Centre (m) at time ``t`` (s), (3,)."""
        return self.center if self._motion is None else self.center + self._motion.at(t)

    def velocity_at(self, t: float) -> np.ndarray:
        """Velocity (m/s) at time ``t`` (s), (3,)."""
        return np.zeros(3) if self._motion is None else self._motion.rate(t)

    def acceleration_at(self, t: float) -> np.ndarray:
        """Acceleration (m/s^2) at time ``t`` (s), (3,)."""
        return np.zeros(3) if self._motion is None else self._motion.acceleration(t)

    def _body(self, p: np.ndarray, t: float) -> np.ndarray:
        return (p - self.center_at(t)) @ self.rotation_at(t)

    def distance(self, p: Any, radius: float = 0.0, t: float = 0.0) -> np.ndarray | float:
        """Signed distance (m) of point(s) ``p`` (shape (3,) or (N, 3)); negative inside."""
        p = np.asarray(p, dtype=float)
        d = self.body_distance(self._body(p.reshape(-1, 3), t))[0] - radius
        return float(d[0]) if p.ndim == 1 else d

    def distance_field(self, p: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`~avoidance.geometry.Obstacle.distance_field`."""
        K, m = p.shape[:2]
        times = np.atleast_1d(t)
        centres = np.array([self.center_at(tk) for tk in times]).reshape(-1, 1, 3)
        if self._turn is None:
            x = ((p - centres) @ self.rotation).reshape(-1, 3)
            d, g, _ = self.body_distance(x)
            return d.reshape(K, m), (g @ self.rotation.T).reshape(K, m, 3)
        R = np.array([self.rotation_at(tk) for tk in times]).reshape(-1, 3, 3)
        R = np.broadcast_to(R, (K, 3, 3))
        x = np.matmul(np.broadcast_to(p - centres, (K, m, 3)), R)
        d, g, _ = self.body_distance(x.reshape(-1, 3))
        world = np.matmul(g.reshape(K, m, 3), np.transpose(R, (0, 2, 1)))
        return d.reshape(K, m), world

    def distance_terms(
        self, p: np.ndarray, p_dot: np.ndarray, p_ddot: np.ndarray, t: float, radius: float = 0.0
    ) -> DistanceTerms:
        """See :meth:`~avoidance.geometry.Obstacle.distance_terms`."""
        one = (np.reshape(p, (1, 3)), np.reshape(p_dot, (1, 3)), np.reshape(p_ddot, (1, 3)))
        d, g, dd, ddd = self.distance_terms_many(*one, t, np.array([radius], dtype=float))
        return float(d[0]), g[0], float(dd[0]), float(ddd[0])

    def distance_terms_many(
        self, p: np.ndarray, p_dot: np.ndarray, p_ddot: np.ndarray, t: float, radius: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """See :meth:`~avoidance.geometry.Obstacle.distance_terms_many`."""
        R = self.rotation_at(t)
        d, g, H = self.body_distance(self._body(p, t))
        r_dot, r_ddot = p_dot - self.velocity_at(t), p_ddot - self.acceleration_at(t)
        if self._turn is not None:  # seen from the turning solid (the module docstring)
            omega, alpha = self._turn.rate(t), self._turn.acceleration(t)
            r = p - self.center_at(t)
            u = r_dot - np.cross(omega, r)
            r_ddot = r_ddot - np.cross(alpha, r) - np.cross(omega, r_dot) - np.cross(omega, u)
            r_dot = u
        w = r_dot @ R
        d_dot = np.einsum("ij,ij->i", g, w)
        curvature = np.einsum("ij,ijk,ik->i", w, H, w)
        d_ddot = np.einsum("ij,ij->i", g, r_ddot @ R) + curvature
        return d - radius, g @ R.T, d_dot, d_ddot

    def _motion_text(self) -> str:
        return ", moving" if self.moving else ""
