"""The one finite-difference helper every Jacobian test goes through.

Central differences of order 2. Configurations are stepped on the manifold with
``pinocchio.integrate`` when a model is given (continuous joints stored as cos/sin step
correctly), so the derivative is with respect to the velocity coordinates (nv columns).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin


def jacobian_fd(
    f: Callable[[np.ndarray], np.ndarray],
    x: np.ndarray,
    *,
    model: pin.Model | None = None,
    eps: float = 1e-6,
) -> np.ndarray:
    """d f / d x at ``x`` by central differences, shape (len(f(x)), nv or len(x))."""
    x = np.asarray(x, dtype=float)
    nv = model.nv if model is not None else x.shape[0]
    columns = []
    for i in range(nv):
        step = np.zeros(nv)
        step[i] = eps
        if model is not None:
            plus, minus = pin.integrate(model, x, step), pin.integrate(model, x, -step)
        else:
            plus, minus = x + step, x - step
        columns.append((np.asarray(f(plus)) - np.asarray(f(minus))) / (2.0 * eps))
    return np.stack(columns, axis=-1)


def time_derivative_fd(
    f: Callable[[np.ndarray], np.ndarray],
    q: np.ndarray,
    v: np.ndarray,
    *,
    model: pin.Model | None = None,
    eps: float = 1e-6,
) -> np.ndarray:
    """d/dt f(q(t)) at t = 0 along q(t) = q + t v (on the manifold if ``model`` is given)."""
    q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    if model is not None:
        plus, minus = pin.integrate(model, q, v * eps), pin.integrate(model, q, -v * eps)
    else:
        plus, minus = q + v * eps, q - v * eps
    return (np.asarray(f(plus)) - np.asarray(f(minus))) / (2.0 * eps)
