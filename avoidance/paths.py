"""Cartesian reference paths as functions of time, with analytic velocity and acceleration.

Every path has a ``duration`` (s) and ``sample(t) -> (p, v, a)``: position (m), velocity (m/s)
and acceleration (m/s^2) in the world frame, each of shape (3,). Before ``t = 0`` a path rests at
its start and after ``duration`` at its end (zero velocity and acceleration), so paths can be
chained with :class:`Sequence` and held with :class:`Hold`.

- :class:`Circle`: the thesis's circles (centre, radius, plane, angular rate, start angle,
  direction).
- :class:`Polygon`: straight segments at constant speed (the thesis's diamond); the velocity
  steps at the corners, where the acceleration is an impulse that is not represented (0).
- :class:`Line`: a straight move with smooth timing (quintic, trapezoidal, or linear).
- :class:`Hold`: a point held still.
- :class:`Sequence`: paths one after the other.
- :class:`Shifted`: a path translated by a constant vector (sweeps move paths around).
- :class:`Clipped`: a path with the part inside walls replaced by its projection on them (the
  thesis's avoided path, SPEC 5.2).
- :func:`thesis_reference`: SPEC 6.3's reference, a hold at the path start then the path.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterable
from typing import Any

import numpy as np

from avoidance.geometry import Obstacle, Wall
from robots.errors import InvalidParameter
from robots.validate import as_scalar, as_vector

__all__ = [
    "Circle",
    "Clipped",
    "Hold",
    "Line",
    "Path",
    "Polygon",
    "Sequence",
    "Shifted",
    "path_centre",
    "thesis_reference",
]

Sample = tuple[np.ndarray, np.ndarray, np.ndarray]


class Path(ABC):
    """A Cartesian reference ``t -> (p, v, a)`` over ``[0, duration]`` (s, m, m/s, m/s^2)."""

    duration: float

    @abstractmethod
    def _sample(self, t: float) -> Sample:
        """The sample for ``0 <= t <= duration``."""

    def sample(self, t: float) -> Sample:
        """Position (m), velocity (m/s), acceleration (m/s^2) at time ``t`` (s), each (3,)."""
        if t <= 0.0:
            p, v, a = self._sample(0.0)
            return (p, v, a) if t == 0.0 else (p, np.zeros(3), np.zeros(3))
        if t >= self.duration:
            p, _, _ = self._sample(self.duration)
            return p, np.zeros(3), np.zeros(3)
        return self._sample(t)

    def position(self, t: float) -> np.ndarray:
        """Position (m) at time ``t`` (s), shape (3,)."""
        return self.sample(t)[0]

    def sample_many(self, times: Iterable[float]) -> Sample:
        """Samples at many times: three arrays of shape (N, 3)."""
        rows = [self.sample(float(t)) for t in times]
        if not rows:
            empty = np.zeros((0, 3))
            return empty, empty.copy(), empty.copy()
        p, v, a = zip(*rows, strict=True)
        return np.array(p), np.array(v), np.array(a)

    def arguments(self) -> dict[str, Any]:
        """The keyword arguments that rebuild it exactly (``type(p)(**p.arguments())``).

        A cell file (:mod:`controllers.scenarios.cells_file`) writes them; a path of a class
        that does not say them cannot be written.
        """
        raise NotImplementedError(f"{type(self).__name__} does not give its arguments")

    @property
    def start(self) -> np.ndarray:
        """The first point (m), shape (3,)."""
        return self._sample(0.0)[0]

    @property
    def end(self) -> np.ndarray:
        """The last point (m), shape (3,)."""
        return self._sample(self.duration)[0]


def _duration(name: str, value: Any) -> float:
    return as_scalar(name, value, low=0.0, low_open=True)


class Hold(Path):
    """A point held still for ``duration`` s (the thesis's hold phase)."""

    def __init__(self, point: Any, duration: float) -> None:
        self.point = as_vector("point", point, 3)
        self.duration = as_scalar("duration", duration, low=0.0)

    def _sample(self, t: float) -> Sample:
        return self.point.copy(), np.zeros(3), np.zeros(3)

    def arguments(self) -> dict[str, Any]:
        """See :meth:`Path.arguments`."""
        return dict(point=self.point, duration=self.duration)

    def __repr__(self) -> str:
        return f"Hold(point={self.point.tolist()}, duration={self.duration:g})"


class Circle(Path):
    """A circle traversed at constant angular rate.

    ``p(t) = center + radius (cos th u + sin th w)`` with ``th = start_angle + direction omega t``.

    Args:
        center: Centre (m), shape (3,).
        radius: Radius (m, > 0).
        omega: Angular rate (rad/s, > 0); the tool speed is ``radius * omega``.
        axes: Two orthogonal directions (u, w) spanning the plane (normalised here); the default
            is the world x-y plane, the plane of both thesis circles.
        start_angle: ``th`` at t = 0 (rad); 0 starts at ``center + radius u``.
        direction: +1 turns from u towards w (counter-clockwise seen from ``u x w``), -1 back.
        turns: Number of loops (> 0); the duration is ``turns * 2 pi / omega``.
    """

    def __init__(
        self,
        center: Any,
        radius: float,
        omega: float,
        *,
        axes: tuple[Any, Any] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
        start_angle: float = 0.0,
        direction: int = 1,
        turns: float = 1.0,
    ) -> None:
        self.center = as_vector("center", center, 3)
        self.radius = as_scalar("radius", radius, low=0.0, low_open=True)
        self.omega = as_scalar("omega", omega, low=0.0, low_open=True)
        u, w = as_vector("axes[0]", axes[0], 3), as_vector("axes[1]", axes[1], 3)
        nu, nw = np.linalg.norm(u), np.linalg.norm(w)
        if nu < 1e-12 or nw < 1e-12 or abs(u @ w) > 1e-9 * nu * nw:
            raise InvalidParameter("axes", axes, "two non-zero orthogonal 3-vectors")
        self.axes = (u, w)  # as given (the arguments)
        self.u, self.w = u / nu, w / nw
        self.start_angle = as_scalar("start_angle", start_angle)
        if direction not in (1, -1):
            raise InvalidParameter("direction", direction, "+1 (from u towards w) or -1")
        self.direction = int(direction)
        self.turns = as_scalar("turns", turns, low=0.0, low_open=True)
        self.duration = self.turns * 2.0 * np.pi / self.omega

    def _sample(self, t: float) -> Sample:
        th = self.start_angle + self.direction * self.omega * t
        c, s = np.cos(th), np.sin(th)
        radial = c * self.u + s * self.w
        tangent = -s * self.u + c * self.w
        p = self.center + self.radius * radial
        v = (self.direction * self.radius * self.omega) * tangent
        a = -(self.radius * self.omega**2) * radial
        return p, v, a

    def arguments(self) -> dict[str, Any]:
        """See :meth:`Path.arguments`."""
        return dict(
            center=self.center,
            radius=self.radius,
            omega=self.omega,
            axes=self.axes,
            start_angle=self.start_angle,
            direction=self.direction,
            turns=self.turns,
        )

    def __repr__(self) -> str:
        return (
            f"Circle(center={self.center.tolist()}, radius={self.radius:g}, "
            f"omega={self.omega:g}, start_angle={self.start_angle:g}, "
            f"direction={self.direction:+d}, turns={self.turns:g})"
        )


class Polygon(Path):
    """Straight segments through ``vertices`` at constant ``speed`` (m/s).

    Args:
        vertices: Corner points (m), shape (K, 3), K >= 2.
        speed: Tool speed along the segments (m/s, > 0).
        closed: Return from the last vertex to the first.

    The velocity is right-continuous at the corners (the outgoing segment's).
    """

    def __init__(self, vertices: Any, speed: float, *, closed: bool = True) -> None:
        pts = np.asarray(vertices, dtype=float) if not isinstance(vertices, str) else None
        if pts is None or pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 2:
            raise InvalidParameter("vertices", vertices, "an array of shape (K, 3), K >= 2")
        if not np.all(np.isfinite(pts)):
            raise InvalidParameter("vertices", vertices, "finite coordinates")
        self.vertices = pts.copy()
        self.speed = as_scalar("speed", speed, low=0.0, low_open=True)
        self.closed = bool(closed)
        corners = np.vstack([pts, pts[:1]]) if closed else pts
        steps = np.diff(corners, axis=0)
        lengths = np.linalg.norm(steps, axis=1)
        if np.any(lengths < 1e-12):
            raise InvalidParameter("vertices", vertices, "no two consecutive equal vertices")
        self._corners = corners
        self._dirs = steps / lengths[:, None]
        self._arc = np.concatenate([[0.0], np.cumsum(lengths)])
        self.length = float(self._arc[-1])
        self.duration = self.length / self.speed

    def arguments(self) -> dict[str, Any]:
        """See :meth:`Path.arguments`."""
        return dict(vertices=self.vertices, speed=self.speed, closed=self.closed)

    def _sample(self, t: float) -> Sample:
        s = min(self.speed * t, self.length)
        i = int(np.searchsorted(self._arc, s, side="right") - 1)
        i = min(i, len(self._dirs) - 1)
        p = self._corners[i] + (s - self._arc[i]) * self._dirs[i]
        return p, self.speed * self._dirs[i], np.zeros(3)

    def __repr__(self) -> str:
        return f"Polygon({len(self.vertices)} vertices, speed={self.speed:g}, closed={self.closed})"


class Line(Path):
    """A straight move from ``start`` to ``end`` in ``duration`` s with smooth timing.

    Args:
        start: First point (m), shape (3,).
        end: Last point (m), shape (3,).
        duration: Time of the move (s, > 0).
        timing: ``"quintic"`` (zero velocity and acceleration at both ends), ``"trapezoidal"``
            (constant acceleration for ``blend`` of the time at each end, cruise between) or
            ``"linear"`` (constant speed).
        blend: Fraction of the duration spent accelerating, for ``"trapezoidal"`` (0, 0.5].
    """

    def __init__(
        self,
        start: Any,
        end: Any,
        duration: float,
        *,
        timing: str = "quintic",
        blend: float = 0.25,
    ) -> None:
        self.p0 = as_vector("start", start, 3)
        self.p1 = as_vector("end", end, 3)
        self.duration = _duration("duration", duration)
        if timing not in ("quintic", "trapezoidal", "linear"):
            raise InvalidParameter("timing", timing, "'quintic', 'trapezoidal' or 'linear'")
        self.timing = timing
        self.blend = as_scalar("blend", blend, low=0.0, high=0.5, low_open=True)

    def arguments(self) -> dict[str, Any]:
        """See :meth:`Path.arguments`."""
        return dict(
            start=self.p0, end=self.p1, duration=self.duration, timing=self.timing, blend=self.blend
        )

    def _timing(self, t: float) -> tuple[float, float, float]:
        """Normalised progress s(t) in [0, 1] and its first two time derivatives."""
        T = self.duration
        tau = t / T
        if self.timing == "linear":
            return tau, 1.0 / T, 0.0
        if self.timing == "quintic":
            s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
            ds = 30.0 * tau**2 * (1.0 - tau) ** 2 / T
            dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * tau**2) / T**2
            return s, ds, dds
        ta = self.blend * T
        vmax = 1.0 / (T - ta)
        acc = vmax / ta
        if t < ta:
            return 0.5 * acc * t * t, acc * t, acc
        if t <= T - ta:
            return 0.5 * acc * ta * ta + vmax * (t - ta), vmax, 0.0
        r = T - t
        return 1.0 - 0.5 * acc * r * r, acc * r, -acc

    def _sample(self, t: float) -> Sample:
        s, ds, dds = self._timing(t)
        d = self.p1 - self.p0
        return self.p0 + s * d, ds * d, dds * d

    def __repr__(self) -> str:
        return (
            f"Line(start={self.p0.tolist()}, end={self.p1.tolist()}, "
            f"duration={self.duration:g}, timing={self.timing!r})"
        )


class Sequence(Path):
    """Paths one after the other; each starts where the previous one ended."""

    def __init__(self, parts: Iterable[Path]) -> None:
        self.parts = list(parts)
        if not self.parts or not all(isinstance(p, Path) for p in self.parts):
            raise InvalidParameter("parts", parts, "a non-empty list of Path objects")
        for prev, nxt in zip(self.parts, self.parts[1:], strict=False):
            gap = float(np.linalg.norm(prev.end - nxt.start))
            if gap > 1e-9:
                raise InvalidParameter(
                    "parts", nxt, f"a path that starts where the previous ends (gap {gap:.3g} m)"
                )
        self._starts = np.concatenate([[0.0], np.cumsum([p.duration for p in self.parts])])
        self.duration = float(self._starts[-1])

    def _sample(self, t: float) -> Sample:
        i = int(np.searchsorted(self._starts, t, side="right") - 1)
        i = min(max(i, 0), len(self.parts) - 1)
        while i < len(self.parts) - 1 and self.parts[i].duration == 0.0:
            i += 1
        return self.parts[i].sample(t - self._starts[i])

    def start_time(self, index: int) -> float:
        """When part ``index`` begins (s)."""
        return float(self._starts[index])

    def arguments(self) -> dict[str, Any]:
        """See :meth:`Path.arguments`."""
        return dict(parts=self.parts)

    def __repr__(self) -> str:
        return "Sequence([" + ", ".join(repr(p) for p in self.parts) + "])"


class Shifted(Path):
    """``path`` translated by the constant vector ``offset`` (m), shape (3,).

    Velocity and acceleration are the original path's; the duration too.
    """

    def __init__(self, path: Path, offset: Any) -> None:
        if not isinstance(path, Path):
            raise InvalidParameter("path", path, "a Path")
        self.path = path
        self.offset = as_vector("offset", offset, 3)
        self.duration = path.duration

    def _sample(self, t: float) -> Sample:
        p, v, a = self.path._sample(t)
        return p + self.offset, v, a

    def arguments(self) -> dict[str, Any]:
        """See :meth:`Path.arguments`."""
        return dict(path=self.path, offset=self.offset)

    def __repr__(self) -> str:
        return f"Shifted({self.path!r}, offset={self.offset.tolist()})"


def path_centre(path: Path, samples: int = 64) -> np.ndarray:
    """The mean of ``samples`` positions evenly spaced in time over ``[0, duration)`` (m), (3,).

    For a closed constant-speed loop (the thesis's circle, diamond) this is its centre.
    """
    times = np.arange(samples) * (path.duration / samples)
    return path.sample_many(times)[0].mean(axis=0)


class Clipped(Path):
    """``path`` with every point inside a wall replaced by its projection onto the wall.

    This is the thesis's avoided path ``x_d = max(x_ref, x_wall)`` (SPEC 5.2, 6.3) for any
    half-space: ``p_c = p + max(0, clearance - d(p)) n``; its velocity and acceleration lose their
    normal components while the point is clipped (a moving wall's own rate is not added: the
    clipped path is where the point should be, sampled at ``t``). Walls are applied in order,
    which is the exact projection for one wall or mutually orthogonal walls.

    With ``solids=True`` the spheres and solids among ``walls`` clip the path too, after the
    walls: a point closer than ``clearance`` is pushed out along the distance's gradient ``g``
    (``p_c = p + max(0, clearance - d(p)) g``, which lands at ``clearance`` from a ball, a box or
    a capsule), and its velocity and acceleration lose their components along ``g`` (on a
    curved surface the clipped path's own curvature is left out; the global planners use the
    positions only). Without it (the thesis's reference, the metrics' one) only walls clip.
    """

    def __init__(
        self,
        path: Path,
        walls: Iterable[Obstacle],
        clearance: float = 0.0,
        *,
        solids: bool = False,
    ) -> None:
        self.path = path
        given = list(walls)
        self.walls = [w for w in given if isinstance(w, Wall)]
        self.solids = [o for o in given if not isinstance(o, Wall)] if solids else []
        self.clearance = as_scalar("clearance", clearance, low=0.0)
        self.duration = path.duration

    def sample(self, t: float) -> Sample:
        """The clipped sample at time ``t`` (s)."""
        p, v, a = self.path.sample(t)
        return self._clip(p, v, a, t)

    def _sample(self, t: float) -> Sample:
        return self._clip(*self.path._sample(t), t)

    def _clip(self, p: np.ndarray, v: np.ndarray, a: np.ndarray, t: float) -> Sample:
        p, v, a = p.copy(), v.copy(), a.copy()
        for wall in self.walls:
            push = self.clearance - wall.distance(p, t=t)
            if push > 0.0:
                n = wall.normal
                p += push * n
                v -= (n @ v) * n
                a -= (n @ a) * n
        for solid in self.solids:
            d, g = solid.distance_field(p.reshape(1, 1, 3), np.array([t]))
            push = self.clearance - float(d[0, 0])
            if push > 0.0:
                n = g[0, 0]
                p += push * n
                v -= (n @ v) * n
                a -= (n @ a) * n
        return p, v, a

    def __repr__(self) -> str:
        solids = f", solids={self.solids}" if self.solids else ""
        return f"Clipped({self.path!r}, walls={self.walls}{solids}, clearance={self.clearance:g})"


def thesis_reference(path: Path, hold: float) -> Sequence:
    """SPEC 6.3's reference: ``path``'s start held for ``hold`` s, then ``path``.

    The reference starts moving at full speed: its velocity steps at ``t = hold``.
    """
    return Sequence([Hold(path.start, hold), path])
