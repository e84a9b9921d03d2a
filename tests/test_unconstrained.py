"""The unconstrained optimum as a QP's answer (avoidance.qp.unconstrained), and in the tick.

Oracles: OSQP on the same QP at a tight tolerance, numpy's dense solve of ``P x = -q``, and the
rows themselves; in the controller, the same ticks with OSQP every tick.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from fast import examples
from hypothesis import given, settings
from hypothesis import strategies as st

import robots
from avoidance import Wall
from avoidance.paths import Line
from avoidance.qp.unconstrained import UnconstrainedOptimum
from avoidance.qp.workspace import SOLVED, OsqpWorkspace
from controllers import LocalAvoidance, SingleStepAvoidance, SingleStepSettings, simulate
from robots.errors import InvalidParameter


def _qp(seed: int, n: int, m: int, slack: float):
    """A random convex QP whose rows hold the cost's minimum when ``slack`` > 0 (by that much,
    relative) and are shifted across it for ``slack`` < 0."""
    rng = np.random.default_rng(seed)
    L = rng.normal(size=(n, n))
    H = L @ L.T + 1e-2 * np.eye(n)
    q = rng.normal(size=n) * 5
    A = rng.normal(size=(m, n))
    A[rng.random((m, n)) < 0.3] = 0.0
    at_min = A @ np.linalg.solve(H, -q)
    width = np.abs(at_min) * abs(slack) + 0.1
    lower, upper = at_min - width, at_min + width
    if slack < 0:  # one row pushed past the minimum
        row = int(rng.integers(m))
        lower[row] = at_min[row] + width[row]
        upper[row] = lower[row] + 1.0
    lower[rng.random(m) < 0.2] = -np.inf
    return sp.csc_matrix(np.triu(H)), H, q, sp.csc_matrix(A), lower, upper


def _tight(P, q, A, lower, upper):
    ws = OsqpWorkspace(P, A, q=q, l=lower, u=upper, eps_abs=1e-10, eps_rel=1e-10)
    ws.solver.update_settings(max_iter=200_000, polishing=True)
    return ws.solve()


@settings(max_examples=examples(40), deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(1, 8),
    m=st.integers(1, 16),
    slack=st.sampled_from([0.5, 2.0, -0.5]),
)
def test_an_answer_is_osqps_tight_one_and_holds_every_row_exactly(seed, n, m, slack):
    P, H, q, A, lower, upper = _qp(seed, n, m, slack)
    x = np.empty(n)
    found = UnconstrainedOptimum(P, A).solve(P.data, q, A.data, lower, upper, x)
    at_min = A @ np.linalg.solve(H, -q)  # every row holds it by 0.1 at least, or misses it
    assert found == bool(np.all(lower <= at_min) and np.all(at_min <= upper))
    if not found:
        return
    np.testing.assert_allclose(x, np.linalg.solve(H, -q), rtol=1e-10, atol=1e-10)
    Ax = A @ x
    assert np.all(lower <= Ax) and np.all(Ax <= upper)  # no tolerance
    oracle = _tight(P, q, A, lower, upper)
    assert oracle.status == SOLVED
    np.testing.assert_allclose(x, oracle.x, atol=1e-6)
    np.testing.assert_allclose(oracle.y, 0.0, atol=1e-6)  # no row binds at the optimum


def test_a_row_the_minimum_misses_gives_no_answer():
    P, _, q, A, lower, upper = _qp(3, 4, 6, 1.0)
    x = np.empty(4)
    optimum = UnconstrainedOptimum(P, A)
    assert optimum.solve(P.data, q, A.data, lower, upper, x)
    at_min = A @ x
    upper[2] = at_min[2] - 1e-12  # the minimum misses one row by a hair
    assert not optimum.solve(P.data, q, A.data, lower, upper, x)


@pytest.mark.parametrize("which", ["singular", "indefinite", "nan"])
def test_a_cost_that_is_not_positive_definite_gives_no_answer(which):
    _, H, q, A, _, _ = _qp(5, 3, 4, 1.0)
    H = H.copy()
    if which == "singular":
        H[:, 0] = H[0, :] = 0.0
    elif which == "indefinite":
        H[1, 1] = -abs(H[1, 1]) - 10.0
    else:
        H[2, 2] = np.nan
    full = sp.csc_matrix(np.triu(np.ones((3, 3))))  # every upper entry stored
    values = np.array([H[i, j] for j in range(3) for i in range(j + 1)])
    inf = np.full(4, np.inf)
    assert not UnconstrainedOptimum(full, A).solve(values, q, A.data, -inf, inf, np.empty(3))


def test_a_lower_triangle_or_a_wrong_width_is_refused():
    P, H, _, A, _, _ = _qp(1, 3, 4, 1.0)
    with pytest.raises(InvalidParameter, match="upper triangle"):
        UnconstrainedOptimum(sp.csc_matrix(H), A)
    with pytest.raises(InvalidParameter, match="P, A"):
        UnconstrainedOptimum(P, sp.csc_matrix(np.ones((4, 2))))


# ---------------------------------------------------------------------------- in the tick
WALL = Wall((1.0, 0.0, 0.0), 0.3)


@pytest.fixture(scope="module")
def planar():
    return robots.load("planar_2link")


def _run(planar, form, first: bool):
    """A 0.6 s run into the wall; the result and every tick's solver status."""
    q0 = planar.analytic.ik_branch(np.array([0.45, 0.2, 0.0]), "plus")
    ref = Line((0.45, 0.2, 0.0), (0.25, 0.3, 0.0), 1.0)
    # the single-step form's defaults for both: with LocalAvoidance's own tick defaults its plan
    # keeps every row slack on this run, and the ticks where rows bind would go untested
    tick = SingleStepSettings(unconstrained_first=first)
    if form is SingleStepAvoidance:
        ctl = SingleStepAvoidance(planar, obstacles=[WALL], kp=95.0, reference=ref, settings=tick)
    else:
        ctl = LocalAvoidance(planar, obstacles=[WALL], kp=95.0, reference=ref, tick_settings=tick)
    statuses = []

    def policy(t, q, v):
        tau = ctl.torque(q, v, t=t)
        statuses.append((ctl.diagnostics["osqp_status"], ctl.diagnostics["iterations"]))
        return tau

    result = simulate(planar, policy, duration=0.6, q0=q0, v0=np.zeros(2))
    return result, np.array([s for s, _ in statuses]), np.array([i for _, i in statuses])


@pytest.mark.parametrize("form", [SingleStepAvoidance, LocalAvoidance])
def test_the_tick_gives_osqps_answers_where_the_minimum_holds_every_row(planar, form):
    """The same run with OSQP every tick: the torques agree to OSQP's tolerance, the arm stays
    out of the wall, and both kinds of tick occurred (the wall rows bind on some)."""
    (fast, statuses, iterations), (osqp, osqp_statuses, _) = (
        _run(planar, form, True),
        _run(planar, form, False),
    )
    unconstrained = statuses == "unconstrained optimum"
    assert 0.2 < unconstrained.mean() < 1.0
    assert set(osqp_statuses) == {"solved"}
    scale = 1.0 + np.abs(osqp.tau).max()
    np.testing.assert_allclose(fast.tau, osqp.tau, atol=2e-3 * scale)
    assert np.all(iterations[unconstrained] == 0) and np.all(iterations[~unconstrained] > 0)
    tool_x = np.array([planar.ee_position(q)[0] for q in fast.q])
    assert tool_x.min() >= WALL.offset - 1e-6
