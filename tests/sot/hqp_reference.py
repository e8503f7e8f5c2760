"""An independent lexicographic reference, written from the definition for the tests.

Unlike sot.hqp (nullspace elimination, least-squares fast path, active-set sub-solvers), it works
in the full space with an explicit slack for every task row and solves each level with proxqp
(an augmented-Lagrangian method), quadprog taking over when proxqp does not converge:

    level k:  min Σ vₖ² + Σ wₖ² + ε‖x‖²
              s.t. Aₖ x − vₖ = bₖ,  lₖ ≤ Cₖ x − wₖ ≤ uₖ,  bounds on x,
                   for every j < k:  Aⱼ x = Aⱼ x*,  lⱼ + min(wⱼ*, 0) ≤ Cⱼ x ≤ uⱼ + max(wⱼ*, 0)

ε = 1e-9 shifts each cost by at most ε‖x‖². Frozen equalities are kept in an equivalent
full-row-rank form so the active-set solver does not see redundant rows.
"""

from __future__ import annotations

import numpy as np
import proxsuite
import quadprog

EPS = 1e-9
WIDEN = 1e-9


def _qp(H, g, E, e, G, lo, hi):
    """min ½ zᵀHz + gᵀz s.t. E z = e, lo ≤ G z ≤ hi; quadprog, then proxqp."""
    up, dn = np.isfinite(hi), np.isfinite(lo)
    rows = np.vstack([E, -G[up], G[dn]])
    rhs = np.concatenate([e, -hi[up], lo[dn]])
    try:
        return quadprog.solve_qp(H, -g, rows.T.copy(), rhs, E.shape[0])[0]
    except ValueError:
        pass
    nz = H.shape[0]
    qp = proxsuite.proxqp.dense.QP(nz, E.shape[0], G.shape[0])
    qp.settings.eps_abs = 1e-11
    qp.settings.eps_rel = 0.0
    qp.settings.max_iter = 5000
    big = 1e20
    qp.init(
        H,
        g,
        E if E.shape[0] else None,
        e if E.shape[0] else None,
        G if G.shape[0] else None,
        np.maximum(lo, -big) if G.shape[0] else None,
        np.minimum(hi, big) if G.shape[0] else None,
    )
    qp.solve()
    if qp.results.info.status != proxsuite.proxqp.PROXQP_SOLVED:
        raise ValueError(f"reference QP failed (quadprog, then proxqp {qp.results.info.status})")
    return np.array(qp.results.x)


def _independent_rows(rows: np.ndarray, targets: np.ndarray):
    """An equivalent full-row-rank form of a consistent system ``rows x = targets``."""
    if rows.shape[0] == 0:
        return rows, targets
    U, s, Vt = np.linalg.svd(rows, full_matrices=False)
    rank = int(np.count_nonzero(s > 1e-10 * max(1.0, s[0])))
    return Vt[:rank], (U[:, :rank].T @ targets) / s[:rank]


def reference_solve(levels, lower, upper, n, widen: float = WIDEN):
    """Lexicographic optimum by the explicit-slack cascade; returns (x, [level costs])."""
    frozen_eq: list[tuple[np.ndarray, np.ndarray]] = []
    frozen_in: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    costs = []
    x = np.clip(np.zeros(n), lower, upper)
    for level in levels:
        A = np.asarray(level.A, dtype=float).reshape(-1, n)
        C = np.asarray(level.C, dtype=float).reshape(-1, n)
        m, p = A.shape[0], C.shape[0]
        if m + p == 0:
            costs.append(0.0)
            continue
        determined = (
            bool(frozen_eq)
            and _independent_rows(
                np.vstack([a for a, _ in frozen_eq]),
                np.zeros(sum(a.shape[0] for a, _ in frozen_eq)),
            )[0].shape[0]
            == n
        )
        if determined:  # higher levels fix x completely: evaluate, nothing to optimize
            residual = A @ x - level.b
            value = C @ x
            violation = np.maximum(level.lower - value, 0) + np.maximum(value - level.upper, 0)
            costs.append(float(residual @ residual + violation @ violation))
            continue
        size = n + m + p
        H = np.zeros((size, size))
        H[:n, :n] = 2 * EPS * np.eye(n)
        H[n:, n:] = 2 * np.eye(m + p)
        g = np.zeros(size)
        E_rows = [np.hstack([A, -np.eye(m), np.zeros((m, p))])]
        e_vals = [np.asarray(level.b, dtype=float)]
        G_rows = [np.hstack([np.eye(n), np.zeros((n, m + p))])]
        lo_vals, hi_vals = [lower], [upper]
        if frozen_eq:
            Aj, target = _independent_rows(
                np.vstack([a for a, _ in frozen_eq]), np.concatenate([t for _, t in frozen_eq])
            )
            E_rows.append(np.hstack([Aj, np.zeros((Aj.shape[0], m + p))]))
            e_vals.append(target)
        G_rows.append(np.hstack([C, np.zeros((p, m)), -np.eye(p)]))
        lo_vals.append(np.asarray(level.lower, dtype=float))
        hi_vals.append(np.asarray(level.upper, dtype=float))
        for Cj, lj, uj in frozen_in:
            G_rows.append(np.hstack([Cj, np.zeros((Cj.shape[0], m + p))]))
            lo_vals.append(lj)
            hi_vals.append(uj)
        z = _qp(
            H,
            g,
            np.vstack(E_rows),
            np.concatenate(e_vals),
            np.vstack(G_rows),
            np.concatenate(lo_vals),
            np.concatenate(hi_vals),
        )
        x = np.clip(z[:n], lower, upper)  # remove round-off outside the bounds before freezing
        residual = A @ x - level.b
        value = C @ x
        violation = np.maximum(level.lower - value, 0) + np.maximum(value - level.upper, 0)
        costs.append(float(residual @ residual + violation @ violation))
        frozen_eq.append((A, A @ x))
        frozen_in.append(
            (
                C,
                np.minimum(level.lower, value) - widen,
                np.maximum(level.upper, value) + widen,
            )
        )
    return x, costs
