"""A state measured periods late, brought forward (``state_delay``; issue 33's late plant).

Oracles: the delayed plant's own true states (the predictor from the late state against where
the arm is now), the friction formula (what the observer should find), and the same run on the
plant without the delay (a tick told the delay acts as if it had none).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import robots
from controllers import LocalSettings, Mismatch, MismatchedPlant, SingleStepSettings, run
from controllers.online.observer import DisturbanceObserver
from controllers.online.predictor import StatePredictor
from robots.errors import InvalidParameter

DT = 1e-3


def _driven(arm: str, delay: int, seed: int, ticks: int = 40, viscous: float = 0.0):
    """A plant ``delay`` ticks late under seeded torques: ``(plant, seen, true, torques)``."""
    robot = robots.load(arm)
    rng = np.random.default_rng(seed)
    plant = MismatchedPlant(robot, Mismatch(delay=delay, viscous=viscous))
    q0 = robot.random_configuration(rng)
    plant.reset(q0, rng.normal(scale=0.5, size=robot.nv))
    seen, true, sent = [], [], []
    for _ in range(ticks):
        seen.append(tuple(np.copy(x) for x in plant.measure()))
        true.append((plant.q.copy(), plant.v.copy()))
        tau = rng.uniform(-0.3, 0.3, robot.nv) * np.minimum(robot.model.effortLimit, 50.0)
        sent.append(tau)
        plant.step(tau, DT)
    return robot, seen, true, sent


@pytest.mark.parametrize(("arm", "delay"), [("planar_2link", 1), ("crs_3dof", 2), ("panda", 3)])
def test_the_late_state_is_brought_to_where_the_arm_is(arm, delay):
    """From the state seen ``delay`` ticks late, the predictor finds the true state now to
    1e-6 rad and 1e-3 rad/s (its step against the plant's RK4), where the late state is off by
    the whole delay's motion."""
    robot, seen, true, sent = _driven(arm, delay, seed=3)
    predictor = StatePredictor(robot.model, DT, delay)
    worst_q = worst_v = late_q = 0.0
    for k in range(len(seen)):
        q, v = predictor.predict(*seen[k], k * DT)
        if k >= delay:
            worst_q = max(worst_q, np.abs(q - true[k][0]).max())
            worst_v = max(worst_v, np.abs(v - true[k][1]).max())
            late_q = max(late_q, np.abs(seen[k][0] - true[k][0]).max())
        predictor.applied(sent[k])
    assert worst_q < 1e-6 and worst_v < 1e-3
    assert late_q > 100 * worst_q  # the test can tell: the late state is far off


def test_the_observer_pairs_each_velocity_change_with_the_torque_that_made_it():
    """Viscous friction, the state one tick late: through the predictor, the observer's
    estimate is, tick for tick, the estimate an observer of the undelayed states would have had
    a tick before (the same filter on the same residuals); the observer alone, pairing each
    change with the next torque, is off from it by the torque's change over a tick."""
    robot, seen, true, sent = _driven("planar_2link", 1, seed=5, ticks=200, viscous=2.0)
    limit = np.full(robot.nv, 1e3)
    paired, alone, undelayed = (DisturbanceObserver(robot.nv, DT, 150.0, limit) for _ in "abc")
    predictor = StatePredictor(robot.model, DT, 1, paired)
    data = robot.model.createData()

    def observe(observer, q, v, t):
        M = pin.crba(robot.model, data, q)
        observer.correct(M, pin.nonLinearEffects(robot.model, data, q, v), v, t)

    expected, off_paired, off_alone = [], [], []
    for k in range(len(seen)):
        observe(undelayed, *true[k], k * DT)
        expected.append(undelayed.estimate.copy())
        predictor.predict(*seen[k], k * DT)
        observe(alone, *seen[k], k * DT)
        if k >= 2:
            off_paired.append(np.abs(paired.estimate - expected[k - 1]).max())
            off_alone.append(np.abs(alone.estimate - expected[k - 1]).max())
        predictor.applied(sent[k])
        undelayed.applied(sent[k])
        alone.applied(sent[k])
    assert max(off_paired) < 1e-9
    assert np.median(off_alone) > 0.1  # N m: the late pairing's error
    assert np.abs(np.array(expected[50:])).max() > 0.5  # the friction is there to be found


@pytest.mark.parametrize("form", ["single-step", "local"])
def test_a_tick_told_the_delay_runs_as_on_the_plant_without_it(form):
    """Fig 4.7 on the exact model read one tick late: told ``state_delay = 1`` the run keeps
    to the undelayed one within 0.1 mm of the tool, where untold it is off by more."""
    kind = LocalSettings if form == "local" else SingleStepSettings
    now = run("fig4_7", form, plant=Mismatch())
    told = run("fig4_7", form, plant=Mismatch(delay=1), settings=kind(state_delay=1))
    untold = run("fig4_7", form, plant=Mismatch(delay=1))
    off_told = np.abs(told.ee - now.ee).max()
    off_untold = np.abs(untold.ee - now.ee).max()
    assert off_told < 1e-4
    assert off_untold > 2 * off_told
    assert told.metrics["max_penetration"] <= 0.05e-3


@pytest.mark.parametrize("kind", [SingleStepSettings, LocalSettings])
def test_a_negative_or_fractional_delay_is_refused(kind):
    for bad in (-1, 0.5):
        with pytest.raises(InvalidParameter, match="state_delay"):
            kind(state_delay=bad)
