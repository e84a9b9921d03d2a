"""The relaxed fallback's dense QP solver (DAQP behind the workspace API).

Oracle: OSQP on the same QP, run to a tight tolerance with polishing and no iteration cap to
speak of, and the KKT conditions of the answer.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from avoidance.qp.active_set import ActiveSetWorkspace, default_workspace
from avoidance.qp.workspace import SOLVED, OsqpWorkspace

DATA = Path(__file__).parent / "data"


def _random_qp(seed: int, n: int = 9, m: int = 14):
    rng = np.random.default_rng(seed)
    L = rng.normal(size=(n, n))
    P = L @ L.T + 1e-2 * np.eye(n)
    A = rng.normal(size=(m, n))
    centre = A @ rng.normal(size=n)
    lower, upper = centre - rng.uniform(0.1, 1.0, m), centre + rng.uniform(0.1, 1.0, m)
    lower[rng.random(m) < 0.3] = -np.inf
    return sp.csc_matrix(np.triu(P)), rng.normal(size=n) * 5, sp.csc_matrix(A), lower, upper


def _tight(P, q, A, lower, upper):
    ws = OsqpWorkspace(P, A, q=q, l=lower, u=upper, eps_abs=1e-10, eps_rel=1e-10)
    ws.solver.update_settings(max_iter=200_000, polishing=True)
    return ws.solve()


@pytest.mark.parametrize("seed", range(8))
def test_it_finds_osqps_tight_answer(seed):
    P, q, A, lower, upper = _random_qp(seed)
    ws = ActiveSetWorkspace(P, A)
    ws.update(q=q, l=lower, u=upper)
    mine, oracle = ws.solve(), _tight(P, q, A, lower, upper)
    assert mine.status == SOLVED and oracle.status == SOLVED
    np.testing.assert_allclose(mine.x, oracle.x, atol=1e-6)
    Ax = A @ mine.x
    assert np.all(Ax >= lower - 1e-9) and np.all(Ax <= upper + 1e-9)
    # KKT: P x + q + A' y = 0 with OSQP's sign convention of y
    H = P.toarray() + np.triu(P.toarray(), 1).T
    np.testing.assert_allclose(H @ mine.x + q + A.T @ mine.y, 0.0, atol=1e-6)


def test_an_update_changes_the_values_not_the_structure():
    P, q, A, lower, upper = _random_qp(3)
    ws = ActiveSetWorkspace(P, A)
    P2, A2 = P.copy(), A.copy()
    P2.data *= 2.0
    A2.data *= -1.0
    ws.update(q=q, l=-upper, u=-lower, Px=P2.data, Ax=A2.data)
    np.testing.assert_allclose(ws.solve().x, _tight(P2, q, A2, -upper, -lower).x, atol=1e-6)


def test_an_infeasible_qp_is_primal_infeasible():
    P, q, *_ = _random_qp(5, n=3, m=2)
    A = sp.csc_matrix(np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]))
    ws = ActiveSetWorkspace(P, A)
    ws.update(q=q, l=np.array([1.0, -np.inf]), u=np.array([np.inf, 0.0]))
    assert ws.solve().status == 3  # x0 >= 1 and x0 <= 0


def test_the_relaxed_qp_osqp_could_not_finish_is_solved_exactly():
    """A relaxed fallback QP taken from the Panda's hand resting on a table (the single-step
    collision-geometry test): its slacks cost 10^6, its task 10^-4 to 1."""
    d = np.load(DATA / "relaxed_qp_panda_on_table.npz")
    P, A = sp.csc_matrix(np.triu(d["P"])), sp.csc_matrix(d["A"])
    q, lower, upper, n, ns = d["q"], d["l"], d["u"], int(d["n"]), int(d["ns"])
    ws = default_workspace(P, A, role="relaxed", max_iter=1600)
    assert isinstance(ws, ActiveSetWorkspace)
    ws.update(q=q, l=lower, u=upper)
    mine = ws.solve()
    assert mine.status == SOLVED
    Ax = A @ mine.x
    hard = slice(ns, None)  # the torque rows: they must hold
    assert np.all(Ax[hard] >= lower[hard] - 1e-9) and np.all(Ax[hard] <= upper[hard] + 1e-9)
    oracle = _tight(P, q, A, lower, upper)
    assert oracle.status == SOLVED
    np.testing.assert_allclose(mine.x[:n], oracle.x[:n], rtol=1e-5, atol=1e-3)
    assert isinstance(default_workspace(P, A, role="main"), OsqpWorkspace)
