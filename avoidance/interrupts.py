"""Ctrl-C inside OSQP.

OSQP catches SIGINT while it solves: the solve returns early with the status ``OSQP_SIGINT``
(and prints "Solver interrupted"), and the KeyboardInterrupt the user asked for never reaches
Python. Every armguard solve passes its status through :func:`raise_if_interrupted`, so Ctrl-C
stops a run wherever it lands, instead of being taken for a failed QP (and a fallback).
"""

from __future__ import annotations

import osqp

__all__ = ["OSQP_SIGINT", "raise_if_interrupted"]

#: OSQP's status for a solve stopped by SIGINT.
OSQP_SIGINT = int(osqp.SolverStatus.OSQP_SIGINT)


def raise_if_interrupted(status: int) -> None:
    """Raise KeyboardInterrupt if ``status`` (OSQP's ``info.status_val``) is OSQP_SIGINT."""
    if status == OSQP_SIGINT:
        raise KeyboardInterrupt("interrupted during an OSQP solve")
