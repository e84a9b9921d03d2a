"""The assembled QPs of both on-line forms equal armguard 0.1's, to round-off.

tests/data/golden_qp.npz holds, for the thesis scenarios, panda_wall, crs_redundant,
moving_wall and sphere_obstacle, run as ``controllers.run`` runs them by the 0.1 code (commit
cdf77e7, before the QP was rebuilt from pieces; tests/golden/record_at_0_1.py), a dozen ticks
each: the approach, the switch to the Cartesian task, ticks with distance rows on, free ticks.
For each: the tick's inputs, the look-ahead form's memory before it, and the data it handed
OSQP (scaled P, q, A, l, u). Each tick is replayed here on a fresh controller, the memory put
back, and its data compared entry by entry.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

import robots
from avoidance.qp import OsqpWorkspace
from controllers import SingleStepAvoidance, SingleStepSettings, scenarios
from controllers.experiments.methods import start_configuration
from controllers.online import PlanMemory
from controllers.online.horizon.qp import HorizonAvoidance

GOLDEN = Path(__file__).parent / "data" / "golden_qp.npz"
SCENARIOS = (
    "fig4_5",
    "fig4_6",
    "fig4_7",
    "fig4_8",
    "fig4_12",
    "panda_wall",
    "crs_redundant",
    "moving_wall",
    "sphere_obstacle",
)
ROUND_OFF = 1e-12  # relative to the largest entry of each array
RECORDED = {"local": "local", "single-step": "reactive"}  # the forms' keys as 0.2 recorded them


@pytest.fixture(scope="module")
def golden():
    with np.load(GOLDEN) as data:
        return dict(data)


class _Recording(OsqpWorkspace):
    """The real workspace, keeping the vectors of its last update."""

    def update(self, q=None, l=None, u=None, Px=None, Ax=None):  # noqa: E741
        self.seen = {"q": np.array(q), "l": np.array(l), "u": np.array(u)}
        super().update(q, l, u, Px, Ax)


def _controller(form: str, sc):
    robot = robots.load(sc.robot)
    kw = dict(
        obstacles=sc.walls,
        points=sc.points,
        kp=sc.kp,
        kv=sc.kv,
        dt=sc.dt,
        reference=sc.reference(),
        task_axes=sc.task_axes,
        workspace=_Recording,
    )
    if form == "local":
        return robot, HorizonAvoidance(robot, settings=sc.settings, **kw)
    # the QP as recorded at cdf77e7, before the disturbance observer (its estimate, tiny on the
    # exact plant, moves h; it is tested on its own in test_plants.py); handed to OSQP every
    # tick (the unconstrained optimum, when it holds, is tested in test_unconstrained.py)
    settings = SingleStepSettings(disturbance_bandwidth=0.0, unconstrained_first=False)
    return robot, SingleStepAvoidance(robot, settings=settings, **kw)


def _close(new: np.ndarray, old: np.ndarray) -> float:
    """The largest difference relative to the largest entry (bounds beyond 1e30 are 1e30)."""
    new, old = np.clip(new, -1e30, 1e30), np.clip(old, -1e30, 1e30)
    return float(np.max(np.abs(new - old), initial=0.0) / (1.0 + np.max(np.abs(old), initial=0.0)))


def _memory(g: dict, base: str) -> PlanMemory:
    def get(name):
        return g[f"{base}/{name}"].copy() if f"{base}/{name}" in g else None

    t_prev = get("t_prev")
    return PlanMemory(get("x_prev"), None if t_prev is None else float(t_prev), get("a_applied"))


@pytest.mark.parametrize("form", ["local", "single-step"])
@pytest.mark.parametrize("name", SCENARIOS)
def test_the_assembled_qp_equals_the_recorded_one(golden, name, form):
    sc = scenarios.get(name)
    robot, ctl = _controller(form, sc)
    key = f"{name}/{RECORDED[form]}"
    shape = tuple(golden[f"{key}/shape"])
    q_start = start_configuration(robot, sc)
    ticks = golden[f"{key}/ticks"]
    assert len(ticks) >= 8
    for i in ticks:
        base = f"{key}/{i}"
        if form == "local":
            ctl.memory = _memory(golden, base)
        t, q, v = float(golden[f"{base}/t"]), golden[f"{base}/q"], golden[f"{base}/v"]
        joint = {"q_ref": q_start} if bool(golden[f"{base}/joint"]) else {}
        ctl.torque(q, v, t=t, check=False, **joint)
        A = sp.coo_matrix(
            (golden[f"{base}/qp_Ax"], (golden[f"{key}/A_rows"], golden[f"{key}/A_cols"])),
            shape=shape,
        ).toarray()
        P = sp.coo_matrix(
            (golden[f"{base}/qp_Px"], (golden[f"{key}/P_rows"], golden[f"{key}/P_cols"])),
            shape=(shape[1], shape[1]),
        ).toarray()
        seen = ctl.workspace.seen
        assert _close(ctl.assembly.A.toarray(), A) <= ROUND_OFF, (i, "A")
        assert _close(ctl.assembly.P.toarray(), P) <= ROUND_OFF, (i, "P")
        for vec in ("q", "l", "u"):
            assert _close(seen[vec], golden[f"{base}/qp_{vec}"]) <= ROUND_OFF, (i, vec)
        assert ctl.diagnostics["fallback"] == str(golden[f"{base}/fallback"])
