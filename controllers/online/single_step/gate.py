r"""Every command part of a verified stop: the tick's safety gate.

Before a tick sends a torque, :class:`Gatekeeper` checks that from the state the torque leads to
(one period on, the command's acceleration held) the arm can still be brought to rest clear of
every obstacle: a stop slowed along a joint path within the torque, velocity and position
limits, checked on the model (:class:`~avoidance.stops.StopVerifier`). The paths tried, in
order:

1. ``"plan"``: the look-ahead plan the tick tracks (:class:`~controllers.LocalAvoidance`),
   from the time the command ends, moved onto the state it leads to (its offset in velocity
   blended out over ``stop_blend``), the plan's end velocity held past its end: the plan
   already keeps clear of the walls, and slowing along it keeps its path;
2. ``"command"``: the motion the command starts, its acceleration held
   (``dq(s) = v s + a s^2 / 2``);
3. ``"line"``: the straight line the velocity points along.

The first that holds is the new *backup*: its torque is sent, and its stop is kept. When none
holds, the tick sends the backup's own command instead (``diagnostics["command"]`` is
``"backup"``): the kept stop, tracked by computed torque (:mod:`.backup`: the stop's
velocity change over the period, with the model at the period's middle, the mean the held
torque must give) and a PD law (``stop_kp``, ``stop_kv``), or the plain brake
(:mod:`avoidance.stops.brake`) when that is the backup.

Where the backup cannot be carried out (torque limits too weak to bring the arm to rest and hold
it against gravity: no stop is verified from anywhere), the tick sends its own torque. Where
obstacles move, the backup's clearance is taken again every tick (the rest of its stop
where the obstacles will be, and the arm at rest after it for ``stop_hold`` s). When even that
goes into an obstacle (something comes at the arm faster than any stop can keep clear of), no
stop is verified, stopping is no safer than the tick's own torque, and the tick sends its own
(``command`` ``"qp"``, ``stop_clearance`` negative).

Which controllers have a gate: every single-step tick with checked points, link capsules or
the URDF's collision geometry, obstacles (or self-collision pairs) and ``verified_stop`` on (the
default), :class:`~controllers.LocalAvoidance`'s tick included. With ``geometry="capsules"``
its stops check each capsule as spheres on its axis (:mod:`avoidance.stops.cover`: exact
against walls, within half their spacing against solids); with ``geometry="collision"`` each
convex hull, against the obstacles and against the other links of its self-collision pairs
(:mod:`avoidance.stops.geometry_clearance`: coal at the samples, separating planes with their
sag between them). Capsules kept clear of each other are the one case left without a gate: a
backup must not take what it does not check in (the rows hold it). ``HorizonAvoidance``'s own
QP has none.

The argument. A stop is kept only when verified; the backup's command follows it, so the state
it leads to lies on a stop that is still verified (the rest of the same stop). Starting from a
state with a verified stop, the arm therefore never leaves the states that have one, and never
comes nearer an obstacle than the level the stops were verified to: ``min(safety_distance,
the first backup's clearance)``, less twice ``stop_tolerance``. The first backup is the straight
line's stop or, where that does not hold, the plain brake rolled out on the model (the one
adversarial searches take to say a start can be kept clear). Where even that goes in (a plant
counted heavier than the model makes its figure pessimistic: a fast CRS start whose brake the
heavier count puts 46.7 mm into a wall, which the brake with the observer keeps 0.74 mm clear
of on the mismatched plant), the level is 0 (or, from a start inside, where the arm is): the
gate sends the brake until a stop is verified clear, instead of letting the arm anywhere above
the pessimistic figure (18.9 mm in, before).
What it assumes: the plant is the model (the command's acceleration is what the arm does over
the period; a plant that is not the model takes the arm off the stop by what the disturbance
observer has not caught up with); the state is now, or its delay is known (``state_delay``: the
tick brings it forward, :mod:`~controllers.online.predictor`); a moving obstacle moves as its
motion says, and the stop answers for it until the arm is at rest.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from avoidance.collision import CapsulePairs
from avoidance.stops import JointPath, StopCheck, StopVerifier
from avoidance.stops.brake import roll_out_brake
from avoidance.stops.cover import Cover, capsule_cover
from avoidance.stops.geometry_clearance import GeometryClearance
from avoidance.stops.kernels import (
    acceleration_of,
    command_step,
    plan_offset,
    row_sums,
    symmetric,
)
from controllers.online.frames import PointFrames
from controllers.online.settings import SingleStepSettings
from controllers.online.setup import Setup
from controllers.online.single_step.backup import BackupLaw
from controllers.online.single_step.tracked_plan import TrackedPlan, offset_stop

__all__ = ["GateFigures", "Gatekeeper"]

_NOT_CARRIED_OUT = ("torque limits", "still moving", "too many stages")  # a stop's why
_OWN = ("command", "line")  # the paths the gate fills in place
_SPACING = (0.01, 0.02)  # m: the capsules' spheres, the safety distance apart within these


def _checked_places(frames: PointFrames, setup: Setup, s: SingleStepSettings) -> Cover:
    """What the stops check: the points, and the link capsules' spheres (``blend`` None: none)."""
    point_frames = [frames.frame_ids[i] for i in frames.point_frames]
    if not isinstance(setup.collision, CapsulePairs):  # none, or coal's (their own side)
        return Cover(frames.model, point_frames, None, frames.radii, 0.0)
    spacing = float(np.clip(s.safety_distance, *_SPACING))
    capsules = setup.collision.capsules
    return capsule_cover(frames.model, point_frames, frames.radii, capsules, spacing)


def _covered(collision) -> bool:
    """Whether the gate checks what the rows keep clear: the points, capsules and coal's pairs.

    The capsules' self-collision pairs are not covered (a stop checks their spheres against
    the obstacles only); coal's (convex hulls, ``geometry="collision"``) are, self pairs too.
    """
    return not isinstance(collision, CapsulePairs) or not np.any(collision.own)


def _stop_verifier(checked: Cover, setup: Setup, s: SingleStepSettings) -> StopVerifier:
    """The verifier of the gate's stops: the checked places, the arm's limits, the settings."""
    return StopVerifier(
        checked.model,
        checked.frame_ids,
        checked.radii,
        setup.obstacles,
        torque_limit=setup.torque_limit,
        q_min=setup.q_min,
        q_max=setup.q_max,
        v_max=setup.v_max,
        share=s.stop_torque_share,
        samples=s.stop_samples,
        tolerance=s.stop_tolerance,
        max_time=s.stop_max_time,
        hold=s.stop_hold,
        model_error=s.stop_model_error,
        blend=checked.blend,
        geometry=_shapes_checked(checked, setup, s),
    )


def _shapes_checked(checked: Cover, setup: Setup, s: SingleStepSettings):
    """The stops' side for coal's pairs (convex hulls, self pairs), or None (none, or capsules)."""
    if setup.collision is None or isinstance(setup.collision, CapsulePairs):
        return None
    return GeometryClearance(
        checked.model, setup.collision, hold=s.stop_hold, error=s.stop_model_error
    )


def _at_rest(model: pin.Model) -> JointPath:
    """A quadratic path at rest at the neutral configuration: a buffer the gate fills."""
    zero = np.zeros(model.nv)
    return JointPath.quadratic(pin.neutral(model), zero, zero)


class GateFigures(NamedTuple):
    """What the gate did on a tick (the report's stop fields).

    Attributes:
        command: ``"qp"`` (the tick's own torque, verified) or ``"backup"``.
        stop_clearance: The backup's verified clearance (m).
        stop_time: Its duration, how long it takes to come to rest (s).
        stop_kind: Its path: ``"plan"``, ``"command"``, ``"line"``, ``"rest"`` or ``"brake"``.
    """

    command: str = "qp"
    stop_clearance: float = np.inf
    stop_time: float = 0.0
    stop_kind: str = ""


class Gatekeeper:
    """The tick's safety gate (the module docstring).

    Args:
        frames: The tick's point frames (their model holds the points as frames).
        setup: The controller's checked arguments.
        s: Its settings (``safety_distance``, ``stop_*``, ``plain_brake_gain``).

    Attributes:
        backup: The kept stop (:class:`~avoidance.stops.StopCheck`), None before the first tick.
        figures: The last tick's :class:`GateFigures`.
    """

    def __init__(self, frames: PointFrames, setup: Setup, s: SingleStepSettings) -> None:
        checked = _checked_places(frames, setup, s)
        model, blend = checked.model, checked.blend
        self.verifier = _stop_verifier(checked, setup, s)
        self.covered = blend is not None  # the tick's own distances are the points' alone
        self.model, self.dt, self.s = model, setup.dt, s
        self.limit = self.verifier.limit  # the torque limits (N m), none as 1e30
        self.kp, self.kv = s.stop_kp, s.stop_kv
        #: The backup's own command (:class:`~.backup.BackupLaw`).
        self.law = BackupLaw(model, self.verifier.data, setup.dt, self.limit, s)
        n = frames.model.nv
        self._L, self._M, self.row_sums, self._zero = *np.zeros((2, n, n)), *np.zeros((2, n))
        self.reserve = self.limit - self.verifier.usable  # the torque a stop leaves (N m)
        self.flat = frames.model.nq == frames.model.nv  # positions add (no quaternion joints)
        self._step = tuple(np.empty(n) for _ in range(4))  # a, q1, v1, stepped: gate's own
        self._quads = {k: [_at_rest(model), _at_rest(model)] for k in _OWN}  # two a kind
        self.reset()

    @classmethod
    def made_for(
        cls, frames: PointFrames, setup: Setup, s: SingleStepSettings
    ) -> Gatekeeper | None:
        """The gate of a controller, or None where it has none.

        None: off (``verified_stop=False``), nothing to check (no point, capsule or shape, or
        no obstacle and no self pair), or link capsules kept clear of each other (the stops
        check their spheres against obstacles only, and a backup must not take the rest in:
        the rows hold it).
        """
        own = setup.collision is not None and bool(np.any(setup.collision.own))
        checked = (len(setup.points) or setup.collision is not None) and (
            len(setup.obstacles) or own
        )
        if not s.verified_stop or not checked or not _covered(setup.collision):
            return None
        return cls(frames, setup, s)

    def warm_up(self, q: np.ndarray, M: np.ndarray, h: np.ndarray) -> None:
        """Run every kernel of the gate once, so that no tick pays for numba's compilation.

        At ``q`` (rad) with the mass matrix ``M`` (its upper triangle read) and bias ``h``
        there; the gate is reset after.
        """
        n, ver = self.model.nv, self.verifier
        M = symmetric(M, self._M) or self._M
        v, zero = np.full(n, 1e-3), np.zeros(n)
        stages = JointPath.from_stages(
            q, np.array([0.0, 0.01]), np.zeros((2, n)), np.vstack([v, v]), np.zeros((2, n)), 0.02
        )
        moved = stages.moved_onto(self.model, 0.005, q, v, self.s.stop_blend)
        for path in (JointPath.quadratic(q, v, zero), moved):
            check = ver.along(path, 0.0, -np.inf, kind="compile")
            s = np.linspace(0.0, 0.01, 3)
            P = np.zeros((3, ver.points, 3))
            ver.clearance.along(path, s, P, lambda x: x, -1e9)
            ver.clearance.far_bound(s, np.zeros((n, 3)), np.zeros((ver.points, 1)), zero)
            self.backup = check._replace(beta=max(check.beta, 1.0))
            self.law.command(self.backup, q, v, 0.0, M, h)
        acceleration_of(M, h, h, self._L, np.zeros(n))
        row_sums(M, self.row_sums)
        z, R = np.zeros(n), ver.levers
        fit = (R, self.kp, self.kv, self.row_sums, z, self.reserve, 0.0)
        plan_offset(stages.starts, stages.dq, stages.vel, stages.acc, 0.0, q, q, v, *fit)
        command_step(M, h, h, q, v, self.dt, self.flat, self._L, *(np.zeros(n) for _ in range(4)))
        symmetric(M, self._M)
        self.reset()

    def reset(self) -> None:
        """Forget the backup (a new motion)."""
        self.backup: StopCheck | None = None
        #: The first backup's clearance, at most the safety distance, and at least 0 or the
        #: arm's clearance where it started if that is in (m): less a tolerance, the floor no
        #: kept stop's level goes below, so that the tolerance does not add up (None: no backup
        #: yet). Where the first backup goes in from a start outside (on the model a start no
        #: brake keeps clear, on a plant counted heavier its pessimistic figure), no stop is
        #: kept that goes in: the gate sends the backup, a brake, until one is verified clear;
        #: from a start inside, none that goes deeper.
        self.anchor: float | None = None
        self._command = "qp"  # the last tick's: its figures are made when read
        self._lost = False  # an obstacle came at the arm faster than the backup kept clear of
        self._reach: dict[str, float] = {}  # each path's last stop length, the next's guess

    @property
    def figures(self) -> GateFigures:
        """The last tick's :class:`GateFigures` (made when read, not every tick)."""
        b = self.backup
        if b is None:
            return GateFigures()
        return GateFigures(self._command, b.clearance, b.duration, b.kind)

    @property
    def _floor(self) -> float:
        """The lowest level a kept stop sets (m): the first backup's clearance less a tolerance.

        A backup verified to it stays within two tolerances of the first.
        """
        return self.anchor - self.s.stop_tolerance

    @property
    def level(self) -> float:
        """The clearance a new stop must keep (m): the safety distance, or the backup's.

        Never below the first backup's (:attr:`anchor`) less a tolerance.
        """
        if self.backup is None:
            return self.s.safety_distance
        return min(self.s.safety_distance, max(self.backup.clearance, self._floor))

    def gate(
        self, q, v, t: float, a, tau, M, h, plan: TrackedPlan | None = None, bias=None, near=None
    ):
        """The torque to send and its acceleration: ``(tau, a)`` or the backup's.

        Args:
            q: Configuration (rad), (nq,).
            v: Velocity (rad/s), (nv,).
            t: Time (s).
            a: The command's acceleration (rad/s^2), (nv,), as the tick solved it (the gate
                takes the torque's own, ``M^-1 (tau - h)``: a clipped torque does less).
            tau: The command (N m), (nv,).
            M: The mass matrix at ``q`` (upper triangle read).
            h: The bias torque the tick used (N m), the observer's estimate taken off.
            plan: The plan the tick tracks (its path's origin at the tick's end, its stops
                as the planner checked them), or None.
            bias: The observer's estimate (N m), (nv,), or None.
            near: The points' clearances now (m), (m, o) (the tick's), or None.
        """
        if self.backup is None or self._lost:
            self._first(q, v, t)
            self._lost = False
        a, q1, v1, stepped = self._step
        flat, dt = self.flat, self.dt  # what the torque does (a clipped one's is not the QP's)
        if not command_step(M, h, tau, q, v, dt, flat, self._L, a, q1, v1, stepped):
            a[:] = np.linalg.solve(np.triu(M) + np.triu(M, 1).T, tau - h)
            step = dt * (v + (0.5 * dt) * a)
            q1[:], v1[:], stepped[:] = step + q if flat else step, v + dt * a, np.abs(step)
        if not flat:
            q1 = pin.integrate(self.model, q, q1)
        level = self._level(t)
        if plan is not None and plan.stops is not None:  # the planner's stop, if it fits
            check = offset_stop(plan, t, q1, v1, self._fit(level, M, bias))
            if check is not None:
                self._keep(check, "qp")
                return tau, a.copy()
        near = None if near is None or self.covered else (near, stepped)
        for kind, path in self._paths(q1, v1, a, plan):
            reach = self._reach.get(kind, 0.0)
            check = self.verifier.along(
                path, t + dt, level, kind=kind, bias=bias, reach=reach, near=near
            )
            if check.beta > 0.0:
                self._reach[kind] = check.length
            if check.ok:
                self._keep(check, "qp")
                return tau, a.copy()
        if self._hopeless(level):
            self._keep(check, "qp")
            self._lost = self.verifier.moving  # the next tick starts again from its state
            return tau, a.copy()
        symmetric(M, self._M)
        out = self.law.command(self.backup, q, v, t, self._M, h)
        self._keep(self.backup, "backup")
        return out

    def _level(self, t: float) -> float:
        """The clearance a new stop must keep (m): the safety distance, or the backup's.

        With still obstacles, never below the first backup's (:attr:`anchor`) less one
        ``stop_tolerance``: a stop is verified to its level less that tolerance, and were the
        level always the last backup's, each new backup could keep that much less than the one
        before (on the Panda the kept clearance walked down 10 um at a time, to 0.057 mm into
        the wall). So a kept stop stays within two tolerances of the first backup. With obstacles
        that move, the backup's clearance is taken again from now (the rest of its stop, and the arm
        at rest after it for ``stop_hold`` s): an obstacle coming at the arm may take more of
        it than was known when it was kept, and a new stop then need not do better than the
        backup.
        """
        if not self.verifier.moving:
            return self.level
        b, s = self.backup, self.s
        floor = min(s.safety_distance, b.clearance) - s.stop_tolerance
        return min(s.safety_distance, self.verifier.rest_of(b, t - b.start, floor))

    def _hopeless(self, level: float) -> bool:
        """Whether no verified stop can be had: then the tick's own torque is sent.

        The backup cannot be carried out (the torque limits cannot bring the arm to rest and
        hold it: too weak for gravity, say), or an obstacle comes at the arm faster than the
        backup's stop keeps clear of (its rest goes in by more than ``stop_tolerance``; the next
        tick then starts again from its own state: the straight line's stop, or the plain
        brake). With still obstacles a backup that goes in is still kept: no new stop may go in
        deeper.
        """
        if self.backup.why in _NOT_CARRIED_OUT:
            return True
        return level < -self.s.stop_tolerance and self.verifier.moving

    def _fit(self, level: float, M, bias) -> Gatekeeper:
        """This tick's figures for :func:`~.tracked_plan.offset_stop`."""
        self.floor = level - self.s.stop_tolerance
        row_sums(M, self.row_sums)
        self.bias = self._zero if bias is None else bias
        return self

    def _paths(self, q1, v1, a, plan: TrackedPlan | None):
        """The paths to try, ``(kind, path)``: the plan's, the command's, the line."""
        if plan is not None:
            path = plan.path
            yield "plan", path.moved_onto(self.model, path.origin, q1, v1, self.s.stop_blend)
        yield "command", self._quadratic("command", q1, v1, a)
        yield "line", self._quadratic("line", q1, v1, None)

    def _quadratic(self, kind: str, q, v, a) -> JointPath:
        """A :meth:`~avoidance.stops.JointPath.quadratic` path of the gate's own, filled in place.

        Two a kind, so that the one the backup follows is never overwritten; ``a`` None: the
        line (its acceleration stays 0).
        """
        pair = self._quads[kind]
        held = self.backup.path if self.backup is not None else None
        path = pair[1] if pair[0] is held else pair[0]
        path.base[:] = q
        path.vel[0] = v
        if a is not None:
            path.acc[0] = a
        return path

    def _keep(self, check: StopCheck, command: str) -> None:
        self.backup = check
        self._command = command

    def _first(self, q, v, t: float) -> None:
        """The first backup: the straight line's stop, or the plain brake where that fails."""
        line = self.verifier.along(
            JointPath.quadratic(q, v, np.zeros_like(v)), t, self.s.safety_distance, kind="line"
        )
        if line.ok:
            self.backup = line
            self.anchor = min(self.s.safety_distance, line.clearance)
            return
        brake = roll_out_brake(
            self.verifier,
            q,
            v,
            t,
            self.s.safety_distance,
            gain=self.s.plain_brake_gain,
            dt=self.dt,
        )
        self.backup = brake if brake.clearance > line.clearance else line
        now = self.verifier.at_rest(q, t, -np.inf).clearance  # where the arm is
        self.anchor = min(self.s.safety_distance, max(self.backup.clearance, min(now, 0.0)))
