"""Fixed-step closed-loop simulation: a controller at a fixed period, a plant stepped between.

Every control period ``dt`` the policy is called once with the state the plant lets it measure
and returns a torque, which is held constant (zero-order hold) while the plant advances over the
period. The plant (:mod:`controllers.plants`) is by default the controller's own model under
Pinocchio's ABA, integrated by one of two stated integrators:

- ``"rk4"``: classical fourth-order Runge-Kutta on (q, v), configurations stepped with
  ``pinocchio.integrate``;
- ``"euler"``: semi-implicit (symplectic) Euler, ``v += dt a``, then ``q = q (+) dt v``;

and ``substeps`` steps per control period (the torque still held over the whole period). Other
plants: a mismatched model (``"mismatch"``, ``"payload"``, any
:class:`~controllers.plants.Mismatch`), MuJoCo (``"mujoco"``), or your own
:class:`~controllers.plants.Plant`. The recording holds the plant's true state. Optional torque
saturation clips the command at the model's effort limits before it reaches the plant.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

import numpy as np
import pinocchio as pin

from avoidance.paths import Path
from controllers.plants import INTEGRATORS, Mismatch, Plant, make_plant
from controllers.plants.base import check_substeps
from robots.errors import ArmguardError, InvalidParameter
from robots.robot import Robot
from robots.validate import as_scalar

__all__ = ["INTEGRATORS", "SimulationDiverged", "SimulationResult", "simulate"]

Policy = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


class SimulationDiverged(ArmguardError):
    """The plant state or the commanded torque became non-finite.

    Attributes:
        t: Simulation time of the failure (s).
        what: Which quantity.
    """

    def __init__(self, t: float, what: str) -> None:
        self.t = float(t)
        self.what = what
        super().__init__(f"simulation diverged at t = {t:.6g} s: {what} is not finite")


@dataclass
class SimulationResult:
    """What a run recorded, one row per control tick (N + 1 rows, the last the final state).

    Attributes:
        t: Times (s), shape (N + 1,).
        q: Configurations (rad), shape (N + 1, nq).
        v: Joint velocities (rad/s), shape (N + 1, nv).
        tau: Torques applied over the following period (N m), shape (N + 1, nv); the last row is
            the command at the final state.
        ee: Tool position (world, m), shape (N + 1, 3).
        ee_ref: Cartesian reference at each tick (m), shape (N + 1, 3); NaN if none was given.
        diagnostics: Per-tick controller diagnostics, name to array of N + 1 rows.
        metadata: Robot name, dt, integrator and whatever the caller adds (JSON-serialisable).
        metrics: Scalar figures of the run (filled by ``controllers.run``).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    ee: np.ndarray
    ee_ref: np.ndarray
    diagnostics: dict[str, np.ndarray] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, float] = field(default_factory=dict)

    def save(self, path: str | FilePath) -> FilePath:
        """Write the result to a ``.npz`` file (arrays, plus metadata and metrics as JSON)."""
        path = FilePath(path)
        arrays = {k: getattr(self, k) for k in ("t", "q", "v", "tau", "ee", "ee_ref")}
        arrays.update({f"diag__{k}": v for k, v in self.diagnostics.items()})
        meta = json.dumps({"metadata": self.metadata, "metrics": self.metrics})
        np.savez_compressed(path, __json__=np.array(meta), **arrays)
        return path if path.suffix == ".npz" else path.with_suffix(path.suffix + ".npz")

    @classmethod
    def load(cls, path: str | FilePath) -> SimulationResult:
        """Read a result written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as f:
            meta = json.loads(str(f["__json__"]))
            diag = {k[6:]: f[k] for k in f.files if k.startswith("diag__")}
            return cls(
                *(f[k] for k in ("t", "q", "v", "tau", "ee", "ee_ref")),
                diagnostics=diag,
                metadata=meta["metadata"],
                metrics=meta["metrics"],
            )


def simulate(
    robot: Robot,
    policy: Policy,
    *,
    duration: float,
    dt: float = 1e-3,
    q0: Any = None,
    v0: Any = None,
    integrator: str = "rk4",
    substeps: int = 1,
    saturate: bool = False,
    reference: Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    on_interrupt: str = "raise",
    plant: str | Plant | Mismatch | None = None,
) -> SimulationResult:
    """Run ``policy`` in closed loop on ``robot`` (or on ``plant``) for ``duration`` s.

    Args:
        robot: The controller's arm (and the plant's model, unless ``plant`` says otherwise).
        policy: ``policy(t, q, v) -> tau``, called once per control period; if it has
            ``diagnostics`` (a mapping), its scalar and fixed-shape entries are recorded every
            tick.
        duration: Simulated time (s, > 0).
        dt: Control period (s), in (0, 0.1].
        q0: Initial configuration (default ``robot.q0``).
        v0: Initial velocity (default 0).
        integrator: ``"rk4"`` or ``"euler"`` (semi-implicit), for the Pinocchio plants.
        substeps: Plant steps per control period (>= 1).
        saturate: Clip torques at ``robot.effort_limit``.
        reference: Cartesian reference recorded as ``ee_ref`` (not used for control).
        progress: Called as ``progress(ticks_done, ticks_total)`` every 100 ticks and at the end
            (a progress bar).
        on_interrupt: What Ctrl-C (``KeyboardInterrupt``) during the run does: ``"raise"``
            (default) lets it through; ``"return"`` stops and returns the ticks recorded so far:
            a valid result with ``metadata["interrupted"] = True`` and ``"interrupted_at"``
            (the time of its last tick, s). ``armguard run`` saves that on Ctrl-C.
        plant: The arm the policy drives: a name of :data:`~controllers.plants.PLANTS`
            (default ``"exact"``: ``robot``'s model), a :class:`~controllers.plants.Mismatch`,
            or a :class:`~controllers.plants.Plant` of your own (``integrator`` and
            ``substeps`` are then its own). The policy gets the plant's measurement (late or
            noisy if the plant says so); the result records its true state, and
            ``metadata["plant"]`` says which plant ran.

    Raises:
        InvalidParameter: bad arguments.
        SimulationDiverged: the state or the torque stopped being finite.
    """
    duration = as_scalar("duration", duration, low=0.0, low_open=True)
    dt = as_scalar("dt", dt, low=0.0, high=0.1, low_open=True)
    _check_options(integrator, substeps, on_interrupt)
    q = robot.q0.copy() if q0 is None else robot.check_configuration(q0, "q0")
    v = np.zeros(robot.nv) if v0 is None else robot.check_velocity(v0, "v0")
    plant = make_plant(plant, robot, integrator=integrator, substeps=substeps)
    plant.reset(q, v)
    rec = _Recording(robot, round(duration / dt) + 1, dt, reference)
    limit = robot.effort_limit if saturate else None
    interrupted = False
    try:
        _closed_loop(plant, policy, rec, limit, dt, progress)
    except KeyboardInterrupt:
        if on_interrupt == "raise":
            raise
        interrupted = True
    meta: dict[str, Any] = {
        "robot": robot.name,
        "dt": dt,
        "integrator": integrator,
        "substeps": substeps,
        "saturate": bool(saturate),
        "plant": plant.describe(),
    }
    return rec.result(meta, interrupted)


def _closed_loop(plant: Plant, policy: Policy, rec: _Recording, limit, dt: float, progress):
    """The run, tick by tick, into ``rec``.

    Every tick: the plant's measurement, the policy's torque, the true state recorded, the
    plant stepped one period with the torque held.
    """
    steps, nv = len(rec.t) - 1, rec.robot.nv
    for k in range(steps + 1):
        t = rec.t[k]
        q_seen, v_seen = plant.measure()
        tau = _command(policy, t, q_seen, v_seen, nv, limit)
        q, v = plant.state()
        rec.tick(k, q, v, tau, getattr(policy, "diagnostics", None))
        if progress is not None and (k % 100 == 0 or k == steps):
            progress(k + 1, steps + 1)
        if k == steps:
            break
        plant.step(tau, dt)
        q, v = plant.state()
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise SimulationDiverged(t + dt, "the plant state")


def _command(policy: Policy, t: float, q, v, nv: int, limit) -> np.ndarray:
    """The policy's torque at ``t``, checked finite, clipped to ``limit`` if given."""
    tau = np.asarray(policy(t, q, v), dtype=float)
    if tau.shape != (nv,) or not np.all(np.isfinite(tau)):
        raise SimulationDiverged(t, "the commanded torque")
    return tau if limit is None else np.clip(tau, -limit, limit)


def _check_options(integrator: str, substeps: Any, on_interrupt: str) -> None:
    if integrator not in INTEGRATORS:
        raise InvalidParameter("integrator", integrator, "'rk4' or 'euler'")
    check_substeps(substeps)
    if on_interrupt not in ("raise", "return"):
        raise InvalidParameter("on_interrupt", on_interrupt, "'raise' or 'return'")


class _Recording:
    """The rows of a run, preallocated; ``done`` of them recorded so far."""

    def __init__(self, robot: Robot, rows: int, dt: float, reference: Path | None) -> None:
        self.robot, self.reference = robot, reference
        self.data = robot.model.createData()
        self.t = np.arange(rows) * dt
        self.q, self.v = np.zeros((rows, robot.nq)), np.zeros((rows, robot.nv))
        self.tau, self.ee = np.zeros((rows, robot.nv)), np.zeros((rows, 3))
        self.ee_ref = np.full((rows, 3), np.nan)
        self.diag: dict[str, list] = {}
        self.done = 0

    def tick(self, k: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray, diagnostics) -> None:
        """Record tick ``k``: the state, the torque, the tool, the reference, diagnostics."""
        model, data = self.robot.model, self.data
        self.q[k], self.v[k], self.tau[k] = q, v, tau
        pin.forwardKinematics(model, data, q)
        self.ee[k] = pin.updateFramePlacement(model, data, self.robot.ee_frame_id).translation
        if self.reference is not None:
            self.ee_ref[k] = self.reference.position(self.t[k])
        _record(self.diag, diagnostics, k)
        self.done = k + 1

    def result(self, meta: dict[str, Any], interrupted: bool) -> SimulationResult:
        """The :class:`SimulationResult` of the rows recorded."""
        done = self.done
        arrays = (a[:done] for a in (self.t, self.q, self.v, self.tau, self.ee, self.ee_ref))
        diagnostics = {}
        for name, values in self.diag.items():
            if len(values) < done:
                continue
            try:
                diagnostics[name] = np.array(values[:done], dtype=float)
            except (TypeError, ValueError):  # ragged or non-numeric: not recorded
                continue
        if interrupted:
            meta.update(interrupted=True, interrupted_at=float(self.t[done - 1]) if done else 0.0)
        return SimulationResult(*arrays, diagnostics, meta)


def _record(store: dict[str, list], diagnostics: Any, k: int) -> None:
    """Append the numeric diagnostics of tick ``k``; a name missing at any tick is dropped.

    ``diagnostics`` is a mapping (a :class:`~controllers.TickReport` or a dict), or anything
    else (nothing recorded).
    """
    if hasattr(diagnostics, "as_dict"):
        diagnostics = diagnostics.as_dict()
    if not isinstance(diagnostics, dict):
        return
    for name, value in diagnostics.items():
        if isinstance(value, (bool, int, float, np.floating, np.integer, np.ndarray)):
            column = store.setdefault(name, [])
            if len(column) == k:
                column.append(value)
