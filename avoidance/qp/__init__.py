"""QPs made of pieces: variables in named blocks, declared terms, one assembly, one OSQP workspace.

- :mod:`~avoidance.qp.variables`: the decision vector's blocks and their units;
- :mod:`~avoidance.qp.pieces`: the two kinds of piece, a cost term and a row family;
- :mod:`~avoidance.qp.assembly`: the QP of a list of pieces, its structure built once;
- :mod:`~avoidance.qp.relaxed`: the relaxed fallback QP derived from the soft rows;
- :mod:`~avoidance.qp.workspace`: the persistent OSQP solver and its typed result;
- :mod:`~avoidance.qp.active_set`: DAQP's dual active-set solver behind the same API, for the
  relaxed QP (``default_workspace``: the controllers' default factory);
- :mod:`~avoidance.qp.unconstrained`: the cost's own minimum, the QP's exact answer when it
  holds every row (a tick whose rows are all slack needs no solver);
- :mod:`~avoidance.qp.sparse`: CSC matrices whose values are rewritten in place.
"""

from avoidance.qp.active_set import ActiveSetWorkspace, default_workspace
from avoidance.qp.assembly import BINDING, Assembly
from avoidance.qp.pieces import Cost, Entries, Rows, Soft, Tightest
from avoidance.qp.relaxed import RelaxedOutcome, RelaxedProblem
from avoidance.qp.sparse import csc_with_map
from avoidance.qp.unconstrained import UnconstrainedOptimum
from avoidance.qp.variables import Block, Variables
from avoidance.qp.workspace import (
    OSQP_INFINITY,
    SOLVED,
    SOLVER_ERROR,
    STATUS_NAMES,
    UNCONSTRAINED,
    OsqpWorkspace,
    SolveResult,
    Workspace,
    WorkspaceFactory,
    status_name,
)

__all__ = [
    "BINDING",
    "OSQP_INFINITY",
    "SOLVED",
    "SOLVER_ERROR",
    "STATUS_NAMES",
    "UNCONSTRAINED",
    "ActiveSetWorkspace",
    "Assembly",
    "Block",
    "Cost",
    "Entries",
    "OsqpWorkspace",
    "RelaxedOutcome",
    "RelaxedProblem",
    "Rows",
    "Soft",
    "SolveResult",
    "Tightest",
    "UnconstrainedOptimum",
    "Variables",
    "Workspace",
    "WorkspaceFactory",
    "csc_with_map",
    "default_workspace",
    "status_name",
]
