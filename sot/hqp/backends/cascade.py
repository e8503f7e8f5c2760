"""Generic cascade of QPs with explicit inequality slacks, one QP per level.

Level k is solved over ``z = (x, v)``, ``v`` the (q_k,) slacks of its inequality rows::

    minimise    ||A_k x - b_k||^2 + ||v||^2 + eps_k ||x||^2
    subject to  Q x = e                       (frozen equalities of the levels above)
                lf <= Cf x <= uf              (frozen, relaxed inequalities of the levels above)
                lower_k <= C_k x - v <= upper_k
                lower <= x <= upper           (hard bounds)

with ``eps_k = settings.regularization * scale_k`` (``scale_k``: largest squared row norm of the
level, at least 1). After the solve the equality rows are frozen as ``A_k x = A_k x*``: the new
directions are orthonormalised against ``Q`` (SVD, ``rank_tol``) so ``Q`` keeps full row rank
even for redundant or rank-deficient tasks. The inequality slack found is frozen as relaxed
bounds ``[lower + min(v, 0), upper + max(v, 0)]`` widened by ``freeze_tol``. Every QP answer is
checked (solver status, finiteness, hard and frozen constraints); on failure the cascade stops
and returns the previous level's point.

The inner QP solver is pluggable (:class:`LevelQPSolver`): proxqp workspaces per level, or any
solver through qpsolvers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from sot.hqp.backends.base import BackendOutput, start_point
from sot.hqp.problem import Problem
from sot.hqp.settings import HQPSettings


@dataclass(frozen=True)
class LevelQP:
    """Dense QP ``min 0.5 z'Pz + q'z`` s.t. ``E z = e``, ``lo <= G z <= hi``, ``lb <= z <= ub``.

    Attributes:
        P: (nz, nz) positive definite Hessian.
        q: (nz,) gradient.
        E: (r, nz) equality rows (full row rank). e: (r,) targets.
        G: (s, nz) inequality rows. lo, hi: (s,) bounds (may hold infinities).
        lb, ub: (nz,) variable bounds (may hold infinities).
    """

    P: np.ndarray
    q: np.ndarray
    E: np.ndarray
    e: np.ndarray
    G: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    lb: np.ndarray
    ub: np.ndarray


class LevelQPSolver(Protocol):
    """Solves the QP of one cascade level; may keep a workspace per level index."""

    def solve(self, index: int, qp: LevelQP) -> tuple[np.ndarray | None, str, int | None]:
        """Return ``(z, error, iterations)``; ``error`` is empty on success."""
        ...


def _build_level_qp(
    problem: Problem,
    k: int,
    Q: np.ndarray,
    e: np.ndarray,
    frozen: tuple[np.ndarray, np.ndarray, np.ndarray],
    settings: HQPSettings,
) -> LevelQP:
    """Assemble the QP of level ``k`` given the frozen constraints of the levels above."""
    level = problem.levels[k]
    n = problem.n
    A, b, C = level.A, level.b, level.C
    nq = C.shape[0]
    nz = n + nq
    eps = settings.regularization * level.scale
    P = np.zeros((nz, nz))
    P[:n, :n] = 2.0 * (A.T @ A)
    P[np.arange(n), np.arange(n)] += 2.0 * eps
    P[np.arange(n, nz), np.arange(n, nz)] = 2.0
    q = np.zeros(nz)
    q[:n] = -2.0 * (A.T @ b)
    Cf, lf, uf = frozen
    G = np.zeros((Cf.shape[0] + nq, nz))
    G[: Cf.shape[0], :n] = Cf
    G[Cf.shape[0] :, :n] = C
    G[Cf.shape[0] :, n:] = -np.eye(nq)
    E = np.zeros((Q.shape[0], nz))
    E[:, :n] = Q
    return LevelQP(
        P=P,
        q=q,
        E=E,
        e=e,
        G=G,
        lo=np.concatenate([lf, level.lower]),
        hi=np.concatenate([uf, level.upper]),
        lb=np.concatenate([problem.lower, np.full(nq, -np.inf)]),
        ub=np.concatenate([problem.upper, np.full(nq, np.inf)]),
    )


def _constraint_gap(qp: LevelQP, z: np.ndarray) -> float:
    """Largest violation of the QP's constraints at ``z``."""
    gaps = [np.abs(qp.E @ z - qp.e).max(initial=0.0)]
    value = qp.G @ z
    gaps.append(np.maximum(qp.lo - value, 0.0).max(initial=0.0))
    gaps.append(np.maximum(value - qp.hi, 0.0).max(initial=0.0))
    gaps.append(np.maximum(qp.lb - z, 0.0).max(initial=0.0))
    gaps.append(np.maximum(z - qp.ub, 0.0).max(initial=0.0))
    return float(max(gaps))


def _freeze_equalities(
    Q: np.ndarray, A: np.ndarray, x: np.ndarray, settings: HQPSettings
) -> tuple[np.ndarray, np.ndarray]:
    """Add the row space of ``A`` to the orthonormal rows ``Q``; return ``(Q, Q x)``."""
    if A.shape[0]:
        R = A - (A @ Q.T) @ Q if Q.shape[0] else A
        _, s, Vt = np.linalg.svd(R, full_matrices=False)
        scale = max(1.0, float(np.sqrt(np.einsum("ij,ij->i", A, A).max())))
        rank = int(np.count_nonzero(s > settings.rank_tol * scale))
        if rank:
            Q = np.vstack([Q, Vt[:rank]])
    return Q, Q @ x


class CascadeBackend:
    """Cascade of one QP per level, the inner QP solved by a :class:`LevelQPSolver`."""

    def __init__(self, name: str, n: int, inner: LevelQPSolver, settings: HQPSettings) -> None:
        """Store the inner solver and settings.

        Args:
            name: Backend name reported in solutions.
            n: Number of variables.
            inner: The QP solver used for every level.
            settings: Tolerances and regularization.
        """
        self.name = name
        self.n = n
        self.inner = inner
        self.settings = settings

    def solve(self, problem: Problem) -> BackendOutput:
        """Solve ``problem`` level by level, freezing each level's optimal violation."""
        n, settings = problem.n, self.settings
        x = start_point(problem)
        Q = np.zeros((0, n))
        e = np.zeros(0)
        Cf, lf, uf = np.zeros((0, n)), np.zeros(0), np.zeros(0)
        total_iterations: int | None = 0
        for k, level in enumerate(problem.levels):
            if level.is_empty:
                continue
            if Q.shape[0] >= n:  # x is fully determined by the levels above
                break
            qp = _build_level_qp(problem, k, Q, e, (Cf, lf, uf), settings)
            z, error, iterations = self.inner.solve(k, qp)
            if iterations is None:
                total_iterations = None
            elif total_iterations is not None:
                total_iterations += iterations
            if not error:
                if z is None or z.shape != (qp.P.shape[0],) or not np.all(np.isfinite(z)):
                    error = "QP solver returned no finite solution"
                else:
                    gap = _constraint_gap(qp, z)
                    if gap > settings.feasibility_tol:
                        error = f"QP solution violates its constraints by {gap:.3g}"
            if error:
                return BackendOutput(
                    x=x,
                    failed_level=k,
                    message=f"{self.name} failed on level {k} ({level.name!r}): {error}",
                    iterations=total_iterations,
                )
            x = np.clip(z[:n], problem.lower, problem.upper)
            Q, e = _freeze_equalities(Q, level.A, x, settings)
            if level.C.shape[0]:
                value = level.C @ x
                over = value - np.clip(value, level.lower, level.upper)
                Cf = np.vstack([Cf, level.C])
                lf = np.concatenate([lf, level.lower + np.minimum(over, 0.0) - settings.freeze_tol])
                uf = np.concatenate([uf, level.upper + np.maximum(over, 0.0) + settings.freeze_tol])
        return BackendOutput(x=x, iterations=total_iterations)
