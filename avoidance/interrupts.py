"""Ctrl-C inside OSQP.

OSQP catches SIGINT while it solves (its own ``sigaction`` handler, installed for the solve and
removed after it): the solve returns early with the status ``OSQP_SIGINT`` (and prints "Solver
interrupted"), and the KeyboardInterrupt the user asked for never reaches Python. Worse, a
SIGINT that lands after OSQP's last check of its flag (in the last iteration, or while it
finishes) is swallowed with no trace in the status at all. Every armguard solve passes its
status through :func:`raise_if_interrupted`, which looks at both the status and OSQP's own flag
(its exported ``osqp_is_interrupted``, valid until the next solve starts), so Ctrl-C stops a
run wherever it lands, instead of being taken for a failed QP (and a fallback) or lost.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable

import osqp

__all__ = ["OSQP_SIGINT", "raise_if_interrupted"]

#: OSQP's status for a solve stopped by SIGINT.
OSQP_SIGINT = int(osqp.SolverStatus.OSQP_SIGINT)


def _osqp_flag() -> Callable[[], int] | None:
    """OSQP's ``osqp_is_interrupted``, or None if the extension does not export it.

    It returns nonzero when a SIGINT came during the last solve; the wheels, built with
    interrupt support, export it.
    """
    try:
        from osqp import ext_builtin

        flag = ctypes.CDLL(ext_builtin.__file__).osqp_is_interrupted
    except (ImportError, OSError, AttributeError):  # pragma: no cover - a build without it
        return None
    flag.restype, flag.argtypes = ctypes.c_int, []
    return flag


_FLAG = _osqp_flag()


def raise_if_interrupted(status: int) -> None:
    """Raise KeyboardInterrupt if the last OSQP solve caught a SIGINT.

    Args:
        status: The solve's ``info.status_val``; ``OSQP_SIGINT``, or OSQP's flag set by a
            SIGINT after its last check, raises.
    """
    if status == OSQP_SIGINT or (_FLAG is not None and _FLAG()):
        raise KeyboardInterrupt("interrupted during an OSQP solve")
