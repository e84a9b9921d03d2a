r"""A stop checked on the model: the arm slowed to rest along a joint path, kept clear.

:class:`StopVerifier` answers one question for the tick's safety gate
(:mod:`controllers.online.single_step.gate`): from a state, does slowing down along a given joint
path (:class:`~avoidance.stops.paths.JointPath`) bring the arm to rest within its torque, velocity
and position limits while every checked point keeps its clearance? It samples the path (two
batched Pinocchio RNEA columns a sample give the torque's coefficients there, one forward
kinematics pass per sample the points' places), finds the largest constant path deceleration
the torque limits allow at every sample before the stop's end (:mod:`~avoidance.stops.scaling`),
and bounds each point's clearance between the samples by the chord and the curve's sag
(:mod:`~avoidance.stops.levers`), halving an interval where that bound is too loose. A path
with a sample grid of its own (a plan's) keeps its samples, so that the stops of the ticks that
track it share them. What is proven and what is not:

- the clearance is a lower bound along the whole stop, between the samples too (for any
  obstacle whose distance is 1-Lipschitz in the position; affine for a still wall), for the
  path followed exactly;
- the torque limits are met at the samples with ``share`` of the limits: the rest is the
  reserve for the torque's change between samples and for the feedback that keeps the arm on
  the path (not proven: measured in the tests);
- a moving obstacle is taken where it is at each sample's time, and its change over an interval
  is added to the chord bound; once the arm is at rest the stop says nothing about an obstacle
  that comes to it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from avoidance.geometry import Obstacle
from avoidance.stops.clearance import StopClearance
from avoidance.stops.kernels import assess, at_rest, fill_batch, sample_points
from avoidance.stops.paths import JointPath
from avoidance.stops.places import CheckedPlaces
from robots.inertia import heavier_model

__all__ = ["StopCheck", "StopVerifier"]

_REST = 1e-9  # rad/s: a path slower than this is at rest
_MAX_STAGES = 24  # stage ends inside a stop sampled on both sides (a plan's); more: not verified


class StopCheck(NamedTuple):
    """One stop, checked.

    Attributes:
        kind: Which path it follows (the caller's name: ``"plan"``, ``"command"``, ``"line"``,
            ``"rest"``, ``"brake"``).
        ok: Whether it is verified: within the limits and ``clearance >= level - tolerance``.
        clearance: Its lowest clearance, a lower bound (m); ``-inf`` when not computed.
        duration: How long it takes to come to rest (s).
        beta: Its path deceleration (1/s^2 of the path parameter); 0 for a stop at rest.
        start: The time it starts (s).
        path: The path it follows (None for the brake; at rest, the configuration held).
        why: What failed (``""`` when verified): ``"torque limits"``, ``"joint limits"``,
            ``"velocity limits"``, ``"clearance"`` or ``"still moving"``.
    """

    kind: str
    ok: bool
    clearance: float
    duration: float
    beta: float
    start: float
    path: JointPath | None
    why: str = ""

    @property
    def length(self) -> float:
        """The path parameter at which it comes to rest (s of the path's own time)."""
        return 0.5 / self.beta if self.beta > 0.0 else 0.0


class _Sampled(NamedTuple):
    """A batch's views of its ``K`` samples: configurations, path rates, the two RNEA.

    ``inputs``: RNEA's inputs and output over the batch's 2 K columns, ``(Q, V, A, T)``.
    """

    Q: np.ndarray
    V: np.ndarray
    T: tuple
    inputs: tuple


class _Batch:
    """The buffers of one batch of samples: RNEA's inputs (column per sample) and outputs.

    ``views[K]``: the :class:`_Sampled` views of ``K`` samples, made once.
    """

    def __init__(self, model: pin.Model, K: int) -> None:
        nq, nv = model.nq, model.nv
        self.Q = np.zeros((nq, 2 * K), order="F")
        self.V, self.A, self.T = (np.zeros((nv, 2 * K), order="F") for _ in range(3))
        self.views = [self._views(k) for k in range(K + 1)]

    def _views(self, K: int) -> _Sampled:
        Q, V, A, T = (x[:, : 2 * K] for x in (self.Q, self.V, self.A, self.T))
        return _Sampled(Q[:, :K], V[:, :K], (T[:, :K], T[:, K:]), (Q, V, A, T))


class StopVerifier:
    """Checks stops along joint paths for one model, its points and its obstacles.

    Args:
        model: The model (the points as its frames).
        frame_ids: The checked points' frames, (m,).
        radii: Their radii (m), (m,).
        obstacles: The obstacles.
        torque_limit: The torque limits (N m), (nv,).
        q_min: Lower position limits (rad), (nq,).
        q_max: Upper position limits (rad), (nq,).
        v_max: Velocity limits (rad/s), (nv,).
        share: The share of the torque limits a stop may use (the rest is the reserve).
        samples: Intervals the torque is checked on.
        tolerance: A stop is verified down to ``level - tolerance`` (m).
        refinements: How many halvings the clearance bound may take in all (``2**``).
        max_time: The longest stop verified (s): a slower one is not.
        hold: How long the arm at rest after a stop is checked against moving obstacles (s).
        blend: Points blended from the frames (m, f; :class:`~.places.CheckedPlaces`).
        geometry: The clearance side of the shapes a stop keeps clear too (convex hulls, self
            pairs: :class:`~.geometry_clearance.GeometryClearance` of the same model), or None.
        model_error: How much heavier than the model the plant may be (a fraction): a stop's
            approach to each obstacle is counted that much longer, and it counts on
            ``share / (1 + model_error)`` of the torque limits (the plant needs that much more
            torque to follow it); the plain brake is rolled out on a plant that much heavier
            too (``heavy``; :func:`~avoidance.stops.brake.roll_out_brake`).

    Attributes:
        clearance: The clearance side (:class:`~avoidance.stops.clearance.StopClearance`).
        levers: The points' levers (m), (m, nv).
    """

    def __init__(
        self,
        model: pin.Model,
        frame_ids: Sequence[int],
        radii: np.ndarray,
        obstacles: Sequence[Obstacle],
        *,
        torque_limit: np.ndarray,
        q_min: np.ndarray,
        q_max: np.ndarray,
        v_max: np.ndarray,
        share: float = 0.8,
        samples: int = 4,
        tolerance: float = 1e-5,
        refinements: int = 6,
        max_time: float = 2.0,
        hold: float = 0.25,
        model_error: float = 0.0,
        blend: np.ndarray | None = None,
        geometry: Any = None,
    ) -> None:
        self.model, self.data = model, model.createData()
        #: The heavier plant a brake is rolled out on too (None: the plant is the model).
        self.heavy = heavier_model(model, 1.0 + model_error) if model_error > 0.0 else None
        self.pool = pin.ModelPool(model, 1)
        places = self.places = CheckedPlaces(model, frame_ids, blend, self.data)
        self.frame_ids, self.blend, self.levers = places.frame_ids, places.blend, places.levers
        self.points = places.count  # how many are checked: the frames, or the blend's rows
        self.clearance = StopClearance(
            self._places, radii, self.levers, obstacles, refinements, hold, model_error
        )
        #: The collision pairs' side (:class:`~.geometry_clearance.GeometryClearance`), or None.
        self.geometry = geometry
        #: Whether an obstacle a stop checks moves.
        self.moving = self.clearance.moving or bool(self.geometry and self.geometry.moving)
        self.limit = np.minimum(np.asarray(torque_limit, dtype=float), 1e30)
        self.q_min, self.q_max, self.v_max = q_min, q_max, v_max
        self.flat = model.nq == model.nv
        self.share, self.n, self.tolerance, self.max_time = share, samples, tolerance, max_time
        #: The torque a stop may use (N m), (nv,): a plant up to model_error heavier needs that
        #: much more for the same stop.
        self.usable = share * self.limit / (1.0 + model_error)
        self._low = -self.usable
        self._shifted = (np.zeros(model.nv), np.zeros(model.nv))  # the limits less a bias
        self._zero = np.zeros(model.nv)
        self._unit = np.linspace(0.0, 1.0, samples + 1)
        self._batch = _Batch(model, samples + 1 + 2 * _MAX_STAGES)
        self._P = np.zeros((samples + 1, self.points, 3))
        self._points = np.zeros(samples + 1 + 2 * _MAX_STAGES)
        self._columns = np.arange(samples + 1)
        self._guess = 0.05

    # ------------------------------------------------------------------ the samples
    def positions(self, q: np.ndarray, out: np.ndarray) -> None:
        """The points' places (m) at ``q`` into ``out`` (m, 3)."""
        self.places.positions(q, out)

    def _places(self, path: JointPath, s: float, out: np.ndarray) -> None:
        self.positions(path.state(self.model, s)[0], out)

    def _sample_points(self, path: JointPath, s_end: float) -> np.ndarray | None:
        """Where to sample a stop ending at ``s_end``: evenly, and around every stage end.

        Both sides of every stage end inside it (the path's second derivative, and so the
        torque, jumps there). None when more stage ends lie inside than the batch holds.
        """
        K = sample_points(path.starts, path.origin, s_end, self._unit, self._points)
        return None if K < 0 else self._points[:K]

    def _sample(self, path: JointPath, s: np.ndarray) -> _Sampled:
        """The path's states at ``s`` (from the origin) and one batched RNEA pass of 2 K.

        Its blocks at every sample: the path's torque at its own speed, and the torque of the
        stop that comes to rest at the last sample (:func:`~.kernels.fill_batch`).
        """
        K = len(s)
        views = self._batch.views[K]
        Q, V, A, T = views.inputs
        stages = (path.starts, path.dq, path.vel, path.acc, path.origin, path.base)
        fill_batch(*stages, self.flat, s, Q, V, A)
        if not self.flat:
            for j in range(K):
                Q[:, j] = pin.integrate(self.model, path.base, Q[: self.model.nv, j])
            Q[:, K:] = Q[:, :K]
        pin.rneaInParallel(1, self.pool, Q, V, A, T)
        return views

    # ------------------------------------------------------------------ the check
    def along(
        self,
        path: JointPath,
        start: float,
        level: float,
        *,
        kind: str,
        bias: np.ndarray | None = None,
        reach: float = 0.0,
        near: tuple | None = None,
    ) -> StopCheck:
        """The stop along ``path`` from its origin, checked down to ``level`` (m).

        Args:
            path: The path (its origin the state the stop starts from, at its own speed).
            start: The time the stop starts (s), for moving obstacles.
            level: The clearance it must keep (m).
            kind: Its name in the result.
            bias: A torque the model misses that the command adds (N m, (nv,): the disturbance
                observer's estimate), shifting the limits.
            reach: A guess of the stop's length in path time (s; 0: a default).
            near: ``(clearances, stepped)``: the points' clearances (m, (m, o)) at a state
                ``stepped`` (rad, (nv,), per joint) from the path's origin, if known (the
                tick's own distances): they save its kinematics far from every obstacle.
        """
        if path.origin == 0.0:
            q0, v0 = path.base, path.vel[0]
        else:
            q0, v0, _ = path.state(self.model, 0.0)
        if at_rest(v0, _REST):
            return self.at_rest(q0, start, level, kind=kind, bias=bias)
        if bias is None:
            lo, hi = self._low, self.usable
        else:
            lo, hi = self._shifted
            np.subtract(bias, self.usable, out=lo)
            np.add(bias, self.usable, out=hi)
        s_end = reach if reach > 0.0 else self._guess
        for attempt in range(6):
            s = self._sample_points(path, s_end)
            if s is None:
                return self._failed(kind, start, path, "too many stages", s_end)
            b = self._sample(path, s)
            allowed, broken = assess(
                s, *b.T, lo, hi, b.Q, b.V, self.v_max, self.q_min, self.q_max, self.flat
            )
            if allowed <= 0.0:
                return self._failed(kind, start, path, "torque limits", s_end)
            needed = 0.5 / s_end  # the deceleration that ends the stop at the last sample
            if allowed < needed * (1.0 - 1e-9):  # slower: the stop runs past the samples
                s_end = 0.5 / allowed * 1.2  # past the end it needs, so the next covers it
            elif allowed > 1.3 * needed and attempt < 2:  # much faster: sample the shorter stop
                s_end = 0.5 / allowed * 1.1
            elif 1.0 / needed > self.max_time:
                return self._failed(kind, start, path, "torque limits", s_end)
            else:
                return self._finish(path, s, b, start, level, kind, needed, broken, near)
        return self._failed(kind, start, path, "torque limits", s_end)

    def _failed(self, kind: str, start: float, path, why: str, s_end: float) -> StopCheck:
        """A stop not verified for ``why``; ``beta`` the last tried (the next call's guess)."""
        return StopCheck(kind, False, -np.inf, np.inf, 0.5 / s_end, start, path, why)

    def _finish(self, path, s, b, start, level, kind, beta, broken, near) -> StopCheck:
        """The clearance of the stop at ``beta`` over its samples, its limits' verdict given."""
        floor, clearance = level - self.tolerance, self.clearance
        stepped = None
        if near is not None:
            near, stepped = near
        elif not clearance.empty:
            self.positions(b.Q[:, 0], self._P[0])
            near = clearance.distances(self._P[:1], np.array([start]))[0]
        clear = clearance.far_bound(s, b.V, near, stepped)
        if not clear >= floor or clearance.moving:  # near, or moving: the chord bounds
            even = self._even(s)
            P = self._P[: len(even)]
            for j, col in enumerate(even):
                self.positions(b.Q[:, col], P[j])
            times = _stop_times(start, beta)
            clear = clearance.along(path, s[even], P, times, floor)
            if clearance.moving and clear >= floor:
                clear = min(clear, clearance.at_rest(P[-1], start + 1.0 / beta))
        if self.geometry is not None and clear >= floor:
            clear = min(clear, self._geometry_along(path, s, b.Q, start, beta, floor))
        duration = 1.0 / beta
        if broken:
            why = "velocity limits" if broken == 1 else "joint limits"
            return StopCheck(kind, False, clear, duration, beta, start, path, why)
        ok = clear >= floor
        return StopCheck(kind, ok, clear, duration, beta, start, path, "" if ok else "clearance")

    def _geometry_along(self, path, s, Q, start: float, beta: float, floor: float) -> float:
        """The collision pairs' lowest clearance over the stop (m), at its even samples."""
        even = self._even(s)
        configurations = Q[:, even].T
        times = _stop_times(start, beta)
        clear = self.geometry.along(path, s[even], configurations, times, floor)
        if self.geometry.moving and clear >= floor:
            clear = min(clear, self.geometry.at_rest(configurations[-1], start + 1.0 / beta))
        return clear

    def rest_of(self, check: StopCheck, e: float, floor: float = -np.inf) -> float:
        """The clearance (m) of the rest of a kept stop, ``e`` s after it started.

        The same path at the same deceleration, where the obstacles will be on the way, then
        the arm at rest where it ends, for ``hold`` s from then (or from now, once it has
        ended): what the stop still answers for, now. Its intervals are halved while their
        bound is below ``floor`` (m; the level it was kept at: a coarser figure than the one it
        was verified with would let the gate give the stop up for no reason).
        """
        path, beta, now = check.path, check.beta, check.start + e
        if path is None:  # the brake: its rollout's figure
            return check.clearance
        if beta <= 0.0 or e >= 1.0 / beta:  # at rest where it ended
            end = 0.5 / beta if beta > 0.0 else 0.0
            return self.at_rest(path.state(self.model, end)[0], now, 0.0).clearance
        end = 0.5 / beta
        s = (e - 0.5 * beta * e * e) + (end - (e - 0.5 * beta * e * e)) * self._unit
        P = self._P[: len(s)]
        for j in range(len(s)):
            self._places(path, s[j], P[j])
        times = _stop_times(check.start, beta)
        clear = self.clearance.along(path, s, P, times, floor)
        clear = min(clear, self.clearance.at_rest(P[-1], check.start + 1.0 / beta))
        if self.geometry is not None and self.geometry.moving:
            Q = np.array([path.state(self.model, x)[0] for x in s])
            clear = min(clear, self.geometry.along(path, s, Q, times, floor))
            clear = min(clear, self.geometry.at_rest(Q[-1], check.start + 1.0 / beta))
        elif self.geometry is not None:  # still: the rest keeps what the whole stop kept
            clear = min(clear, check.clearance)
        return clear

    def _even(self, s: np.ndarray) -> np.ndarray:
        """The columns of the evenly spread samples among ``s`` (stage ends inserted)."""
        if len(s) == self.n + 1:
            return self._columns
        return np.searchsorted(s, self._unit * s[-1] * (1.0 - 1e-14), side="left")

    def at_rest(
        self, q: np.ndarray, start: float, level: float, *, kind: str = "rest", bias=None
    ) -> StopCheck:
        """The arm held at rest at ``q``.

        Within the torque limits against gravity (the observer's ``bias`` taken off), and its
        clearance now (and for ``hold`` s if obstacles move).
        """
        P = np.empty((1, self.points, 3))
        self.positions(q, P[0])
        clear = float(self.clearance.distances(P, np.array([start])).min(initial=np.inf))
        clear = min(clear, self.clearance.at_rest(P[0], start))
        if self.geometry is not None:
            clear = min(clear, self.geometry.now(q, start), self.geometry.at_rest(q, start))
        held = JointPath.quadratic(q, self._zero, self._zero)
        g = pin.computeGeneralizedGravity(self.model, self.data, q)
        if bias is not None:
            g = g - bias
        if np.any(np.abs(g) > self.usable):
            return StopCheck(kind, False, clear, 0.0, 0.0, start, held, "torque limits")
        ok = clear >= level - self.tolerance
        return StopCheck(kind, ok, clear, 0.0, 0.0, start, held, "" if ok else "clearance")


def _stop_times(start: float, beta: float):
    """The stop's times (s) at path parameters: ``start + (1 - sqrt(1 - 2 beta s)) / beta``."""

    def times(s: np.ndarray) -> np.ndarray:
        w = np.maximum(1.0 - 2.0 * beta * s, 0.0)
        return start + (1.0 - np.sqrt(w)) / beta

    return times
