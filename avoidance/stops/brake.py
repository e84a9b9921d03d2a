r"""The plain brake rolled out on the model: the stop that needs no path.

:func:`plain_brake_torque` is computed torque toward rest, clipped at the torque limits:
:math:`\tau = \mathrm{clip}(h - M\,k\,v)`, the law the adversarial searches use to tell a start
state from which some controller can keep clear. :func:`roll_out_brake` integrates it on the
model the way the simulation's plant does (the torque held over each period, classical RK4)
until the arm is at rest, and gives its clearance with the same chord bounds as the paths' (the
rollout's steps as stages: :class:`~avoidance.stops.paths.JointPath`). It costs some hundred
Pinocchio calls: the safety gate calls it only where no path's stop holds (a fast start).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from avoidance.stops.paths import JointPath
from avoidance.stops.verifier import StopCheck, StopVerifier

__all__ = ["plain_brake_torque", "roll_out_brake"]


def plain_brake_torque(
    M: np.ndarray, h: np.ndarray, v: np.ndarray, gain: float, limit
) -> np.ndarray:
    """``clip(h - M (gain v), -limit, limit)`` (N m): ``M`` symmetric (nv, nv), ``v`` rad/s."""
    return np.clip(h - M @ (gain * v), -limit, limit)


def _step(model, data, q, v, tau, dt):
    """One RK4 step of the model's forward dynamics with ``tau`` held; ``(q, v, peak |a|)``."""
    k1 = pin.aba(model, data, q, v, tau).copy()
    q2, v2 = pin.integrate(model, q, 0.5 * dt * v), v + 0.5 * dt * k1
    k2 = pin.aba(model, data, q2, v2, tau).copy()
    q3, v3 = pin.integrate(model, q, 0.5 * dt * v2), v + 0.5 * dt * k2
    k3 = pin.aba(model, data, q3, v3, tau).copy()
    q4, v4 = pin.integrate(model, q, dt * v3), v + dt * k3
    k4 = pin.aba(model, data, q4, v4, tau).copy()
    dq = dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
    peak = np.max(np.abs([k1, k2, k3, k4]), axis=0)
    return pin.integrate(model, q, dq), v + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4), dq, peak


def roll_out_brake(
    verifier: StopVerifier,
    q: np.ndarray,
    v: np.ndarray,
    start: float,
    level: float,
    *,
    gain: float,
    dt: float,
    max_time: float = 2.0,
    rest: float = 1e-4,
) -> StopCheck:
    """The plain brake from ``(q, v)`` at ``start`` (s), on the model, checked down to ``level``.

    Where the verifier is told the plant may be heavier (``verifier.heavy``), the brake is
    rolled out on that plant too, the law still the model's (its gravity error taken as
    caught, as the observer does at rest: the part of a mass error that goes with the
    acceleration is what is left), and the worse of the two is the answer, with no approach
    lengthened: the heavier plant's own rollout says how much farther it goes.

    Args:
        verifier: The model, points, obstacles and limits.
        q: Configuration (rad), (nq,).
        v: Velocity (rad/s), (nv,).
        start: Its time (s).
        level: The clearance it must keep (m).
        gain: ``k`` of the brake (1/s).
        dt: The period the torque is held (s).
        max_time: The longest rollout (s); still moving then, it is not verified.
        rest: At rest below this speed (rad/s, every joint).
    """
    plants = [verifier.model] if verifier.heavy is None else [verifier.model, verifier.heavy]
    error = None if verifier.heavy is None else 0.0
    rolled = [
        _rolled(verifier, plant, q, v, start, level, gain, dt, max_time, rest, error)
        for plant in plants
    ]
    worst = min(rolled, key=lambda check: (check.ok, check.clearance))
    return worst._replace(duration=max(check.duration for check in rolled))


def _rolled(verifier, plant, q, v, start, level, gain, dt, max_time, rest, error) -> StopCheck:
    """The brake (the model's law) rolled out on ``plant``; clearance with ``error``."""
    model, data = verifier.model, verifier.model.createData()
    plant_data = plant.createData()
    heavier = plant is not model
    limit = verifier.limit
    qs, vs, peaks, disp = [q.copy()], [v.copy()], [], [np.zeros(model.nv)]
    for _ in range(round(max_time / dt)):
        if np.abs(v).max() < rest:
            break
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.nonLinearEffects(model, data, q, v)
        if heavier:  # the gravity the plant adds, caught by the observer
            h = h + pin.computeGeneralizedGravity(plant, plant_data, q)
            h = h - pin.computeGeneralizedGravity(model, data, q)
        tau = plain_brake_torque(M, h, v, gain, limit)
        q, v, dq, peak = _step(plant, plant_data, q, v, tau, dt)
        qs.append(q), vs.append(v), peaks.append(peak), disp.append(disp[-1] + dq)
    moving = np.abs(v).max() >= rest
    K = len(qs)
    steps = JointPath(
        qs[0],
        dt * np.arange(K),
        np.array(disp),
        np.array(vs),
        np.vstack([np.array(peaks).reshape(-1, model.nv), np.zeros((1, model.nv))]),
    )
    P = np.empty((K, verifier.points, 3))
    for j in range(K):
        verifier.positions(qs[j], P[j])
    duration = (K - 1) * dt
    times = start + dt * np.arange(K)
    clear = verifier.clearance.of_samples(steps, dt * np.arange(K), P, times, error)
    clear = min(clear, verifier.clearance.at_rest(P[-1], times[-1]))  # a moving obstacle after
    geometry = verifier.geometry
    if geometry is not None:  # at most 21 of the steps: the bound covers the ones between
        kept = np.unique(np.linspace(0, K - 1, min(K, 21)).round().astype(int))
        Q, s = np.array(qs)[kept], dt * kept
        clear = min(clear, geometry.along(steps, s, Q, lambda x: start + x, -np.inf, error=error))
        clear = min(clear, geometry.at_rest(qs[-1], times[-1]))
    ok = (not moving) and clear >= level - verifier.tolerance
    why = "" if ok else ("still moving" if moving else "clearance")
    return StopCheck("brake", ok, clear, duration, 0.0, start, None, why)
