"""Lexicographic optimality of every sot.hqp backend against an independent reference.

The reference below is written from the definition, independently of sot.hqp: a cascade of
QPs with explicit slack variables for *every* task row, solved directly with quadprog (or with
daqp's plain, non-hierarchical QP mode for the backends that use quadprog), equalities of the
levels above eliminated by nullspace parametrisation ``x = x0 + Z y`` and a final separate
minimum-norm QP.
"""

from __future__ import annotations

import daqp
import numpy as np
import pytest
import proxsuite
import quadprog

from sot.hqp import HQPSolver, Level, LevelStatus, solve

PROX = 1e-2  # proximal weight of the reference's proximal-point iterations
PROX_ITERATIONS = 500
REF_WIDEN = 1e-10  # widening of frozen inequality bounds in the reference


def _qp_quadprog(H, g, E, e, G, lo, hi):
    """min 0.5 z'Hz + g'z s.t. E z = e, lo <= G z <= hi (infinite bounds dropped)."""
    up, dn = np.isfinite(hi), np.isfinite(lo)
    Cmat = np.vstack([E, -G[up], G[dn]])
    bvec = np.concatenate([e, -hi[up], lo[dn]])
    if Cmat.shape[0] == 0:
        Cmat = np.zeros((0, H.shape[0]))
    return quadprog.solve_qp(H, -g, Cmat.T, bvec, E.shape[0])[0]


def _qp_daqp(H, g, E, e, G, lo, hi):
    A = np.vstack([E, G])
    bu = np.concatenate([e, hi])
    bl = np.concatenate([e, lo])
    sense = np.zeros(A.shape[0], dtype=np.int32)
    sense[: E.shape[0]] = 5
    z, _, flag, _ = daqp.solve(H, g, A, bu, bl, sense, primal_tol=1e-10)
    assert flag == 1, f"reference daqp failed with flag {flag}"
    return np.asarray(z)


def _qp_proxsuite(H, g, E, e, G, lo, hi):
    nz = H.shape[0]
    qp = proxsuite.proxqp.dense.QP(nz, E.shape[0], G.shape[0])
    qp.settings.eps_abs = 1e-11
    qp.settings.eps_rel = 0.0
    qp.settings.max_iter = 5000
    qp.init(H, g, E if E.shape[0] else None, e if E.shape[0] else None, G, lo, hi)
    qp.solve()
    info = qp.results.info
    solved = info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
    assert solved or max(info.pri_res, info.dua_res) < 1e-8, f"proxqp {info.status}"
    return np.array(qp.results.x)


INNER = {"quadprog": _qp_quadprog, "daqp": _qp_daqp, "proxsuite": _qp_proxsuite}


def _robust_qp(inners):
    """First of the given inner solvers that succeeds (quadprog fails on degenerate vertices)."""

    def qp(*args):
        errors = []
        for name in inners:
            try:
                return INNER[name](*args)
            except (ValueError, AssertionError) as error:
                errors.append(f"{name}: {error}")
        raise AssertionError("reference QP failed: " + "; ".join(errors))

    return qp


def _nullspace(M, tol=1e-9):
    if M.shape[0] == 0:
        return np.eye(M.shape[1])
    _, s, Vt = np.linalg.svd(M, full_matrices=True)
    rank = int(np.sum(s > tol * max(1.0, s[0] if s.size else 0.0)))
    return Vt[rank:].T


def reference_costs(levels, lower, upper, n, inners=("quadprog", "proxsuite")):
    """Independent lexicographic reference; returns (x, level costs)."""
    qp = _robust_qp(inners)
    x0 = np.clip(np.zeros(n), lower, upper)
    Z = np.eye(n)
    frozen = [(np.eye(n), lower.copy(), upper.copy())]
    for lv in levels:
        if lv.is_empty or Z.shape[1] == 0:
            continue
        A = lv.A.reshape(-1, n)
        C = lv.C.reshape(-1, n)
        m, p = A.shape[0], C.shape[0]
        w = np.asarray(lv.weights)
        d = Z.shape[1]
        nz = d + m + p
        # Proximal-point iterations on y: each QP minimises
        # sum w_eq s^2 + sum w_in v^2 + PROX ||y - y_prev||^2, a well-conditioned problem whose
        # fixed point is an exact minimiser of the level cost (no regularization bias).
        H = np.zeros((nz, nz))
        H[:d, :d] = 2 * PROX * np.eye(d)
        H[d:, d:] = 2 * np.diag(w)
        E = np.hstack([A @ Z, -np.eye(m), np.zeros((m, p))])
        e = lv.b - A @ x0
        Gs, los, his = [], [], []
        for Cf, lf, uf in frozen:
            Gs.append(np.hstack([Cf @ Z, np.zeros((Cf.shape[0], m + p))]))
            base = Cf @ x0
            los.append(lf - base)
            his.append(uf - base)
        Gs.append(np.hstack([C @ Z, np.zeros((p, m)), -np.eye(p)]))
        los.append(lv.lower - C @ x0)
        his.append(lv.upper - C @ x0)
        G_all, lo_all, hi_all = np.vstack(Gs), np.concatenate(los), np.concatenate(his)
        y = np.zeros(d)
        for _ in range(PROX_ITERATIONS):
            g = np.zeros(nz)
            g[:d] = -2 * PROX * y
            z = qp(H, g, E, e, G_all, lo_all, hi_all)
            step = np.linalg.norm(z[:d] - y)
            y = z[:d]
            if step < 1e-10:
                break
        x = x0 + Z @ z[:d]
        value = C @ x
        over = value - np.clip(value, lv.lower, lv.upper)
        frozen.append(
            (
                C,
                lv.lower + np.minimum(over, 0) - REF_WIDEN,
                lv.upper + np.maximum(over, 0) + REF_WIDEN,
            )
        )
        Z = Z @ _nullspace(A @ Z)
        x0 = x
    if Z.shape[1]:
        d = Z.shape[1]
        Gs, los, his = [], [], []
        for Cf, lf, uf in frozen:
            Gs.append(Cf @ Z)
            los.append(lf - Cf @ x0)
            his.append(uf - Cf @ x0)
        y = qp(
            2 * np.eye(d),
            2 * Z.T @ x0,
            np.zeros((0, d)),
            np.zeros(0),
            np.vstack(Gs),
            np.concatenate(los),
            np.concatenate(his),
        )
        x0 = x0 + Z @ y
    return x0, np.array([_cost(lv, x0, n) for lv in levels])


def _cost(lv, x, n):
    if lv.is_empty:
        return 0.0
    m = lv.n_eq
    r = lv.A.reshape(-1, n) @ x - lv.b
    v = lv.C.reshape(-1, n) @ x
    viol = np.maximum(lv.lower - v, 0) + np.maximum(v - lv.upper, 0)
    return float(lv.weights[:m] @ r**2 + lv.weights[m:] @ viol**2)


def random_hierarchy(rng, n_max=12):
    """Random hierarchy with rank-deficient, conflicting, empty and inequality levels."""
    n = int(rng.integers(2, n_max + 1))
    K = int(rng.integers(2, 6))
    levels = []
    previous_rows = []
    x_feas = rng.normal(size=n)
    for k in range(K):
        kind = rng.choice(["empty", "eq", "ineq", "mixed"], p=[0.1, 0.35, 0.25, 0.3])
        if kind == "empty":
            levels.append(Level(name=f"empty{k}"))
            continue
        m = int(rng.integers(1, n + 1)) if kind in ("eq", "mixed") else 0
        p = int(rng.integers(1, n + 1)) if kind in ("ineq", "mixed") else 0
        A = rng.normal(size=(m, n))
        if m > 1 and rng.random() < 0.3:  # rank deficient
            r = int(rng.integers(1, m))
            A = rng.normal(size=(m, r)) @ rng.normal(size=(r, n))
        if m and previous_rows and rng.random() < 0.3:  # conflicts with a higher level
            A[0] = previous_rows[int(rng.integers(len(previous_rows)))]
        b = rng.normal(size=m) * 2
        C = rng.normal(size=(p, n))
        center = C @ x_feas + rng.normal(size=p)
        width = rng.uniform(0.0, 1.0, size=p)
        lo = center - width
        hi = center + width
        side = rng.random(p)
        lo[side < 0.25] = -np.inf
        hi[(side >= 0.25) & (side < 0.5)] = np.inf
        weights = rng.uniform(0.1, 10.0, size=m + p) if rng.random() < 0.3 else None
        levels.append(Level(A=A, b=b, C=C, lower=lo, upper=hi, weights=weights, name=f"L{k}"))
        previous_rows.extend(list(A))
    lower = -rng.uniform(0.3, 2.0, size=n)
    upper = rng.uniform(0.3, 2.0, size=n)
    free = rng.random(n) < 0.2
    lower[free] = -np.inf
    upper[free] = np.inf
    if rng.random() < 0.15:  # bounds excluding the origin
        shift = rng.uniform(0.5, 1.0)
        lower = lower + shift + np.where(np.isfinite(lower), 0.0, 0.0)
        upper = upper + shift + 2.5
        lower[~np.isfinite(lower)] = -np.inf
    return n, levels, lower, upper


# Each backend is checked against reference QP solvers it does not use itself.
BACKENDS_AND_REFERENCE = [
    ("auto", ("quadprog", "proxsuite")),
    ("daqp", ("quadprog", "proxsuite")),
    ("proxsuite", ("daqp", "quadprog")),
    ("qpsolvers:quadprog", ("daqp", "proxsuite")),
    ("qpsolvers:daqp", ("quadprog", "proxsuite")),
]


def _check_against_reference(backend, inners, seeds, n_max):
    worst = 0.0
    for seed in seeds:
        rng = np.random.default_rng(seed)
        n, levels, lower, upper = random_hierarchy(rng, n_max=n_max)
        _, ref = reference_costs(levels, lower, upper, n, inners=inners)
        sol = solve(levels, lower, upper, backend=backend)
        assert np.all(np.isfinite(sol.x))
        assert np.all(sol.x >= lower) and np.all(sol.x <= upper)
        assert sol.solved, (seed, [lv.message for lv in sol.levels])
        got = sol.costs
        err = np.abs(got - ref) / np.maximum(1.0, ref)
        worst = max(worst, float(err.max(initial=0.0)))
        assert np.all(err <= 1e-6), (seed, backend, got, ref)
    return worst


@pytest.mark.parametrize(("backend", "inners"), BACKENDS_AND_REFERENCE)
def test_costs_match_reference_on_200_random_hierarchies(backend, inners):
    _check_against_reference(backend, inners, range(200), n_max=12)
