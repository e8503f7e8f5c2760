"""Any QP solver known to qpsolvers as the inner solver of the QP cascade (``qpsolvers:<name>``).

Two-sided rows are split into one-sided ``G z <= h`` rows, keeping only finite bounds, and the
variable bounds are folded into ``G`` too, so solvers without box support work unchanged.
"""

from __future__ import annotations

import numpy as np
import qpsolvers
import qpsolvers.exceptions

from sot.errors import UnknownBackendError
from sot.hqp.backends.cascade import CascadeBackend, LevelQP
from sot.hqp.settings import HQPSettings


class QpsolversLevelSolver:
    """Solves cascade levels with ``qpsolvers.solve_problem(..., solver=name)`` (no workspace)."""

    def __init__(self, solver: str, settings: HQPSettings) -> None:
        """Check that ``solver`` is installed.

        Args:
            solver: qpsolvers solver name, e.g. ``"quadprog"``, ``"daqp"``, ``"proxqp"``.
            settings: Tolerances.

        Raises:
            UnknownBackendError: If qpsolvers does not have that solver available.
        """
        if solver not in qpsolvers.available_solvers:
            raise UnknownBackendError(
                f"qpsolvers solver {solver!r} is not available; installed ones: "
                f"{sorted(qpsolvers.available_solvers)}"
            )
        self.solver = solver
        self.settings = settings

    def _options(self) -> dict[str, float]:
        """Solver-specific accuracy options (proxqp needs tight absolute tolerances)."""
        if self.solver == "proxqp":
            return {"eps_abs": self.settings.qp_eps_abs, "eps_rel": 0.0}
        return {}

    def solve(self, index: int, level_qp: LevelQP) -> tuple[np.ndarray | None, str, int | None]:
        """Solve one level's QP through qpsolvers."""
        nz = level_qp.P.shape[0]
        eye = np.eye(nz)
        blocks, limits = [], []
        for M, lo, hi in ((level_qp.G, level_qp.lo, level_qp.hi), (eye, level_qp.lb, level_qp.ub)):
            up, down = np.isfinite(hi), np.isfinite(lo)
            blocks += [M[up], -M[down]]
            limits += [hi[up], -lo[down]]
        G = np.vstack(blocks)
        h = np.concatenate(limits)
        has_eq = level_qp.E.shape[0] > 0
        problem = qpsolvers.Problem(
            level_qp.P,
            level_qp.q,
            G if G.shape[0] else None,
            h if G.shape[0] else None,
            level_qp.E if has_eq else None,
            level_qp.e if has_eq else None,
        )
        try:
            solution = qpsolvers.solve_problem(problem, solver=self.solver, **self._options())
        except (qpsolvers.exceptions.QPError, ValueError, ArithmeticError, RuntimeError) as error:
            return None, f"{self.solver} raised {error!r}", None
        if not solution.found or solution.x is None:
            return None, f"{self.solver} found no solution", None
        return np.asarray(solution.x, dtype=float), "", None


def make_qpsolvers_backend(solver: str, n: int, settings: HQPSettings) -> CascadeBackend:
    """The ``"qpsolvers:<solver>"`` backend.

    Args:
        solver: qpsolvers solver name.
        n: Number of variables.
        settings: Tolerances.

    Returns:
        The backend.

    Raises:
        UnknownBackendError: If the solver is not available.
    """
    return CascadeBackend(
        f"qpsolvers:{solver}", n, QpsolversLevelSolver(solver, settings), settings
    )
