"""Exact fast path for equality-only hierarchies: cascaded least squares in nested nullspaces.

For levels made only of equalities, level k minimises ``||A_k x - b_k||^2`` over the affine set
left by the levels above, ``x = x_{k-1} + Z_{k-1} y``. With the SVD ``A_k Z_{k-1} = U S V^T``, the
minimum-norm ``y = V S^+ U^T (b_k - A_k x_{k-1})`` is the exact optimum and ``Z_k = Z_{k-1} V_0``
(right singular vectors of zero singular value) spans what is left. Starting from ``x_0 = 0``
this gives the exact minimum-norm lexicographic optimum, without any regularization.

Hard bounds are not enforced: if the result lies within them (to ``feasibility_tol``) it is also
the optimum of the bounded problem (the bounded optimal set is a subset containing it); otherwise
the backend reports itself not applicable and the caller moves to a QP backend.
"""

from __future__ import annotations

import numpy as np

from sot.hqp.backends.base import BackendOutput, bound_violation
from sot.hqp.problem import Problem
from sot.hqp.settings import HQPSettings


class NullspaceBackend:
    """Equality-only exact backend (no workspace; SVDs are recomputed every call)."""

    name = "nullspace"

    def __init__(self, n: int, settings: HQPSettings) -> None:
        """Store the settings.

        Args:
            n: Number of variables.
            settings: Tolerances (``rank_tol``, ``feasibility_tol``).
        """
        self.n = n
        self.settings = settings

    def solve(self, problem: Problem) -> BackendOutput:
        """Solve an equality-only ``problem``; not applicable otherwise or if bounds bind."""
        if not problem.equality_only:
            return BackendOutput(x=np.zeros(problem.n), applicable=False, message="inequalities")
        x = np.zeros(problem.n)
        Z: np.ndarray | None = None  # None stands for the identity (nothing frozen yet)
        for level in problem.levels:
            if level.A.shape[0] == 0:
                continue
            M = level.A if Z is None else level.A @ Z
            if M.shape[1] == 0:
                break
            U, s, Vt = np.linalg.svd(M, full_matrices=True)
            rank = int(np.count_nonzero(s > self.settings.rank_tol * max(1.0, s[0])))
            r = level.b - level.A @ x
            y = Vt[:rank].T @ ((U[:, :rank].T @ r) / s[:rank])
            x = x + (y if Z is None else Z @ y)
            Z = Vt[rank:].T if Z is None else Z @ Vt[rank:].T
        if bound_violation(problem, x) > self.settings.feasibility_tol:
            return BackendOutput(x=x, applicable=False, message="hard bounds become active")
        return BackendOutput(x=np.clip(x, problem.lower, problem.upper))
