"""proxqp (proxsuite dense) as the inner solver of the QP cascade, one workspace per level.

Each level keeps its own ``proxsuite.proxqp.dense.QP``; when the level's dimensions are unchanged
since the previous call it is updated in place and warm-started from its previous primal-dual
result, otherwise it is rebuilt. proxqp's default tolerances are too loose for a strict
hierarchy (the relaxed constraints of lower levels inherit the error), so we ask for
``eps_abs = settings.qp_eps_abs`` (1e-9) and ``eps_rel = 0`` and check the returned status.
"""

from __future__ import annotations

import numpy as np
import proxsuite

from sot.hqp.backends.cascade import CascadeBackend, LevelQP
from sot.hqp.settings import HQPSettings

_proxqp = proxsuite.proxqp


class ProxqpLevelSolver:
    """Solves cascade levels with persistent, warm-started proxqp dense workspaces."""

    def __init__(self, settings: HQPSettings) -> None:
        """Create an empty workspace cache.

        Args:
            settings: Accuracy (``qp_eps_abs``) and iteration cap (``qp_max_iter``).
        """
        self.settings = settings
        self._workspaces: dict[int, tuple[tuple[int, int, int], object]] = {}

    def _configure(self, qp: object) -> None:
        """Apply tight tolerances to a new proxqp workspace."""
        qp.settings.eps_abs = self.settings.qp_eps_abs
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = self.settings.qp_max_iter
        qp.settings.verbose = False

    def solve(self, index: int, level_qp: LevelQP) -> tuple[np.ndarray | None, str, int | None]:
        """Solve one level's QP, reusing the workspace of ``index`` when dimensions match."""
        dims = (level_qp.P.shape[0], level_qp.E.shape[0], level_qp.G.shape[0])
        cached = self._workspaces.get(index)
        E = level_qp.E if dims[1] else None
        e = level_qp.e if dims[1] else None
        G = level_qp.G if dims[2] else None
        lo = level_qp.lo if dims[2] else None
        hi = level_qp.hi if dims[2] else None
        if cached is not None and cached[0] == dims:
            qp = cached[1]
            qp.settings.initial_guess = _proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            qp.update(
                level_qp.P,
                level_qp.q,
                E,
                e,
                G,
                lo,
                hi,
                level_qp.lb,
                level_qp.ub,
                update_preconditioner=True,
            )
        else:
            qp = _proxqp.dense.QP(dims[0], dims[1], dims[2], True)
            self._configure(qp)
            qp.init(level_qp.P, level_qp.q, E, e, G, lo, hi, level_qp.lb, level_qp.ub)
            self._workspaces[index] = (dims, qp)
        qp.solve()
        info = qp.results.info
        if info.status != _proxqp.QPSolverOutput.PROXQP_SOLVED:
            self._workspaces.pop(index, None)
            return None, f"proxqp status {info.status}", int(info.iter)
        return np.array(qp.results.x, dtype=float), "", int(info.iter)


def make_proxsuite_backend(n: int, settings: HQPSettings) -> CascadeBackend:
    """The ``"proxsuite"`` backend: QP cascade with per-level warm-started proxqp workspaces.

    Args:
        n: Number of variables.
        settings: Tolerances.

    Returns:
        The backend.
    """
    return CascadeBackend("proxsuite", n, ProxqpLevelSolver(settings), settings)
