"""Exact lexicographic solve of equality-only hierarchies under box bounds, by an active set of
bounds warm-started from the previous tick.

For a hierarchy whose levels hold only equality rows ``A_k x = b_k`` and hard bounds
``lower ≤ x ≤ upper`` (the IK stacks: frame, CoM and posture tasks plus joint limits), the
lexicographic optimum is fully described by the set W of variables sitting on a bound:

1. *Fixed cascade* — with ``x_W`` fixed on its bounds, the remaining problem is an
   equality-only hierarchy on the free variables F, solved exactly by nullspace least squares
   (column-pivoted QR per level, no QP), then made minimum-norm in the remaining nullspace.
2. *Certificate* — x is the lexicographic optimum iff it is primal feasible (every free
   variable within its bounds) and, for every level k (and the final minimum-norm term), the
   KKT multipliers of the fixed bounds have the right sign: with
   ``g = A_kᵀ r_k + Σ_{j<k} A_jᵀ μ_j`` vanishing on F, ``g_i ≥ 0`` on a lower bound and
   ``g_i ≤ 0`` on an upper bound. The multipliers μ_j of the higher levels (whose optimal
   residuals are frozen: free sign) are recovered from the cascade's own QR factors by one
   backward substitution over the levels, for all levels at once.
3. *Update* — otherwise violated free variables join W and wrong-sign bounds leave it (a
   primal-dual active-set step), for a few iterations.

Each level's problem is convex and these are its KKT conditions, so a certified point is
exactly optimal; anything not certified (iteration cap, inconsistent multipliers in degenerate
cases) returns ``None`` and the caller runs the general cascade with QPs. W is kept between
calls: at a control rate it rarely changes, and the certificate then costs one cascade.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import lapack

from sot.hqp.problem import Problem
from sot.hqp.settings import HQPSettings

#: Primal-dual active-set iterations before giving up (the caller then runs the QP cascade);
#: a call that follows a failed one gets a single iteration.
MAX_ITERATIONS = 4
#: Relative tolerance of the KKT certificate (multiplier signs and stationarity on F).
DUAL_TOL = 1e-9


class _Structure:
    """Row offsets of the stacked levels, with what the one-shot path derives from them."""

    def __init__(self, offsets: tuple[int, ...]) -> None:
        self.offsets = offsets
        counts = [offsets[k + 1] - offsets[k] for k in range(len(offsets) - 1)]
        self.lwork = 4 * (offsets[-1] + max(counts)) + 64 * max(counts)
        self._filling: dict[int, int | None] = {}

    def filling(self, d: int) -> int | None:
        """Index of the first level whose rows reach ``d`` free variables (``None``: none)."""
        try:
            return self._filling[d]
        except KeyError:
            offsets = self.offsets
            found = next((k for k in range(len(offsets) - 1) if offsets[k + 1] >= d), None)
            self._filling[d] = found
            return found


def _structure(offsets: tuple[int, ...]) -> _Structure:
    """The cached :class:`_Structure` of these row offsets (a stack keeps them tick after tick)."""
    found = _STRUCTURES.get(offsets)
    if found is None:
        found = _STRUCTURES[offsets] = _Structure(offsets)
        if len(_STRUCTURES) > 64:
            _STRUCTURES.pop(next(iter(_STRUCTURES)))
    return found


_STRUCTURES: dict[tuple[int, ...], _Structure] = {}


class BoxActiveSet:
    """Warm-started active-set solver for equality-only hierarchies with box bounds.

    Args:
        n: Number of variables.
        settings: Tolerances (``rank_tol`` for the level factorizations, ``freeze_tol`` for
            primal feasibility of the free variables).
    """

    def __init__(self, n: int, settings: HQPSettings) -> None:
        self.n = n
        self.settings = settings
        self._eye = np.eye(n)
        self.at_lower = np.zeros(n, dtype=bool)
        self.at_upper = np.zeros(n, dtype=bool)
        self.iterations = 0  # iterations of the last call (diagnostics)
        self._rank_reference: tuple[np.ndarray, float, float] | None = None
        self._last_certified = True  # the iteration budget of the next call depends on it
        self._refused: np.ndarray | None = None  # rows solve_rows could not certify, last call

    @staticmethod
    def applies(problem: Problem) -> bool:
        """True if no level has inequality rows (the case this solver handles)."""
        return not any([level.C.shape[0] for level in problem.levels])

    def remember(self, x: np.ndarray, problem: Problem) -> None:
        """Take the bounds that ``x`` (from another solver) sits on as the next warm start."""
        tol = self.settings.active_tol
        self.at_lower = x <= problem.lower + tol
        self.at_upper = ~self.at_lower & (x >= problem.upper - tol)

    def solve(self, problem: Problem) -> np.ndarray | None:
        """The certified lexicographic optimum, or ``None`` if it could not be certified."""
        counts = [lv.A.shape[0] for lv in problem.levels if lv.A.shape[0]]
        offsets = (0, *np.cumsum(counts).tolist()) if counts else (0,)
        given = problem.stacked
        if given is not None and given[0] is self._refused:
            return None  # these very rows were refused by solve_rows just before
        if given is not None and given[0].shape[0] == offsets[-1]:
            A, b = given
        elif counts:
            A = np.vstack([lv.A for lv in problem.levels if lv.A.shape[0]])
            b = np.concatenate([lv.b for lv in problem.levels if lv.A.shape[0]])
        else:
            A, b = np.zeros((0, self.n)), np.zeros(0)
        return self.solve_rows(A, b, offsets, problem.lower, problem.upper)

    def solve_rows(
        self,
        A: np.ndarray,
        b: np.ndarray,
        offsets: tuple[int, ...],
        lower: np.ndarray,
        upper: np.ndarray,
    ) -> np.ndarray | None:
        """:meth:`solve` for a hierarchy given as stacked rows: level k is rows
        ``offsets[k]:offsets[k + 1]`` of ``A`` (m, n) and ``b`` (m,); no empty level.

        Returns the certified optimum (n,), or ``None``; the last refused ``A`` is remembered,
        so that the caller's fallback (:meth:`solve` on the same buffer) does not try again.
        """
        at_lower = self.at_lower & np.isfinite(lower)
        at_upper = self.at_upper & np.isfinite(upper) & ~at_lower
        tol = self.settings.freeze_tol
        self._refused = None
        if len(offsets) > 1:
            stacked = _structure(offsets)
            levels = None  # the per-level (A_k, b_k) views, made only if the cascade runs
        else:
            stacked = None
            levels = []
        # after a failed call (an unrelated problem, or a jump) one try only: the caller's QP
        # cascade then runs, and its active set warms the next call
        budget = MAX_ITERATIONS if self._last_certified else 1
        self._last_certified = False
        for iteration in range(1, budget + 1):
            self.iterations = iteration
            fixed = at_lower | at_upper
            any_fixed = bool(fixed.any())
            shot = (
                self._one_shot(A, b, stacked, lower, upper, at_lower, at_upper, fixed, any_fixed)
                if stacked is not None
                else None
            )
            if shot is not None:
                x, wrong = shot
            elif budget == 1:
                self._refused = A
                return None  # a single try: not the slower per-level certificate as well
            else:
                if levels is None:
                    levels = [
                        (A[offsets[k] : offsets[k + 1]], b[offsets[k] : offsets[k + 1]])
                        for k in range(len(offsets) - 1)
                    ]
                x, factors = self._cascade(levels, lower, upper, at_lower, at_upper, fixed)
                wrong = (
                    self._wrong_signs(levels, x, factors, at_lower, at_upper, fixed, lower, upper)
                    if any_fixed
                    else None
                )
                if any_fixed and wrong is None:
                    self._refused = A
                    return None
            # primal feasibility of the free variables (the fixed ones sit on their bounds)
            violation = float(np.maximum(lower - x, x - upper).max())
            if violation <= tol:
                if wrong is None or not wrong.any():
                    return self._accept(x, at_lower, at_upper)
                at_lower = at_lower & ~wrong
                at_upper = at_upper & ~wrong
                continue
            if not math.isfinite(violation):
                self._refused = A
                return None  # NaN: never certified
            below = x < lower - tol
            above = x > upper + tol
            if wrong is not None:
                at_lower = at_lower & ~wrong
                at_upper = at_upper & ~wrong
            at_lower = at_lower | below
            at_upper = at_upper | above
        self._refused = A
        return None

    def _one_shot(self, A, b, stacked, lower, upper, at_lower, at_upper, fixed, any_fixed):
        """Fixed cascade and certificate from one unpivoted QR of the stacked free columns.

        Householder QR of ``[A_0ᵀ A_1ᵀ …]`` restricted to the free variables processes the
        rows level by level: its first m_0 columns of Q span the rows of level 0, the next m_1
        what level 1 adds in their nullspace, and so on, so the cascade is one forward
        substitution. It applies when every diagonal entry of R is above ``rank_tol`` (no level
        is rank-deficient given the higher ones, which is the regular case); ``None`` otherwise
        (the caller then runs the per-level cascade with pivoted QR). Those levels are then met
        exactly (zero residual: their optimum whatever the bounds, so their multipliers need no
        sign). The first level whose rows reach the free dimension (a posture) is not part of
        that QR: it is solved by least squares (LAPACK dgelsy) in the nullspace left by the
        levels above, and must use all of it; without such a level the minimum norm comes last.
        That last objective alone decides the bounds' multipliers: its gradient g, minus the
        higher rows' multipliers μ (one triangular solve: stationarity on the free variables),
        must be ≥ 0 on a lower bound and ≤ 0 on an upper one. Q is never formed: its reflectors
        are applied (LAPACK dormqr).
        Returns (x, wrong-sign bounds or ``None`` if none is fixed) or ``None``.
        """
        offsets = stacked.offsets
        total = A.shape[0]
        if any_fixed:
            free = ~fixed
            x = np.where(at_lower, lower, 0.0)
            np.copyto(x, upper, where=at_upper)
            A_free = A[:, free]
            rhs = b - A.dot(x)
        else:
            free = None
            A_free, rhs, x = A, b, None
        d = A_free.shape[1]
        if d == 0:
            return None
        filling = stacked.filling(d)
        c = total if filling is None else offsets[filling]
        rank_tol = self.settings.rank_tol
        lwork = stacked.lwork
        if c:  # QR of the rows above the filling level only (the filling one comes after)
            head_rows = A_free[:c]
            packed, tau, _, info = lapack.dgeqrf(head_rows.T)
            if info != 0:
                return None
            # each row must stick out of the span of the rows before it, relative to its norm;
            # the Frobenius norm bounds every row norm (the exact per-row test only if needed)
            diagonal = np.abs(packed.diagonal())
            smallest = float(diagonal.min())
            flat = head_rows.ravel()
            if smallest <= rank_tol * max(math.sqrt(float(flat.dot(flat))), 1.0):
                norms = np.sqrt(np.einsum("ij,ij->i", head_rows, head_rows))
                if np.any(diagonal <= rank_tol * np.maximum(norms, 1.0)):
                    return None  # a level is (nearly) rank-deficient given the higher ones
            R = packed[:c, :c]
            y, info = lapack.dtrtrs(R, rhs[:c], lower=0, trans=1)
            if info != 0:
                return None
        if filling is None:
            coefficients = np.zeros((d, 1))
            coefficients[:c, 0] = y
        else:
            end = offsets[filling + 1]
            rows = A_free[c:end]
            if c:
                # Qᵀ (rows)ᵀ: its first c rows give rows·Q₁, the others M = rows·Q₂
                rotated, _, info = lapack.dormqr(b"L", b"T", packed, tau, rows.T, lwork)
                if info != 0:
                    return None
                M = rotated[c:].T
                target = rhs[c:end] - y.dot(rotated[:c])
            else:
                M, target = rows, rhs[c:end]
            width = M.shape[1]
            _, solution, _, rank, info = lapack.dgelsy(
                M, target[:, None], np.zeros(width, dtype=np.int32), rank_tol, lwork
            )
            if info != 0 or rank < width:
                return None  # the filling level leaves freedom: the levels below matter
            if c:
                coefficients = np.empty((d, 1))
                coefficients[:c, 0] = y
                coefficients[c:, 0] = solution[:width, 0]
            else:
                coefficients = None
                x_free = solution[:width, 0]
        if coefficients is not None:
            if c:
                x_free, _, info = lapack.dormqr(b"L", b"N", packed, tau, coefficients, lwork, 1)
                if info != 0:
                    return None
                x_free = x_free[:, 0]
            else:
                x_free = coefficients[:, 0]  # no rows at all: the origin
        if not any_fixed:
            return x_free, None
        x[free] = x_free
        # certificate of the last objective (the filling level, or the minimum norm): its
        # gradient, and Q₁ᵀ of it on F for the higher rows' multipliers, without a reflector
        # pass: Q₁ᵀ x_F = y for the minimum norm, (rows Q₁)ᵀ r (the rotated rows) for a level
        if filling is None:
            gradient = x.copy()
            projected = y if c else None
        else:
            if not self._determined(A[:end]):
                return None  # the levels below and the minimum norm: non-unique multipliers
            residual = rows.dot(x_free) - rhs[c:end]  # the filling level's A x - b
            gradient = residual.dot(A[c:end])
            projected = rotated[:c].dot(residual) if c else None
        scale = max(1.0, float(np.abs(gradient).max()))
        if projected is not None:
            mu, info = lapack.dtrtrs(R, projected, lower=0, trans=0)
            if info != 0:
                return None
            gradient -= mu.dot(A[:c])
        if not math.isfinite(float(gradient.sum())):
            return None  # overflowing multipliers: no certificate
        # at a lower bound the gradient must be ≥ 0, at an upper ≤ 0; tight bounds: any sign
        sign = np.subtract(at_lower, at_upper, dtype=np.int8)
        sign *= upper - lower > self.settings.freeze_tol  # a pinned variable: any sign
        wrong = gradient * sign < -DUAL_TOL * scale
        return x, wrong

    def _determined(self, rows: np.ndarray) -> bool:
        """True if ``rows`` (m, n) have full column rank: their optimal set is one point.

        Certified by Weyl's inequality against a reference matrix whose smallest singular
        value is known: ``σ_min(rows) ≥ σ_min(ref) − ‖rows − ref‖_F``. A control loop's rows
        move little between ticks, so the SVD is recomputed only when that bound runs out.
        """
        if rows.shape[0] < self.n:
            return False
        reference = self._rank_reference
        if reference is not None and reference[0].shape == rows.shape:
            ref_rows, sigma_min, threshold = reference
            change = (rows - ref_rows).ravel()
            if sigma_min - math.sqrt(float(change.dot(change))) > threshold:
                return True
        singular = np.linalg.svd(rows, compute_uv=False)
        threshold = self.settings.rank_tol * max(1.0, float(singular[0]))
        sigma_min = float(singular[-1])
        if not sigma_min > threshold:
            return False
        # keep the reference while it certifies with a margin (half its smallest singular value)
        self._rank_reference = (rows.copy(), sigma_min, max(threshold, 0.5 * sigma_min))
        return True

    def _accept(self, x: np.ndarray, at_lower: np.ndarray, at_upper: np.ndarray) -> np.ndarray:
        self.at_lower, self.at_upper = at_lower, at_upper
        self._last_certified = True
        return x

    def _cascade(self, levels, lower, upper, at_lower, at_upper, fixed):
        """Exact equality-only cascade with ``x_W`` fixed: x (n,) and per-level factors."""
        n = self.n
        x = np.zeros(n)
        if fixed.any():
            x[at_lower] = lower[at_lower]
            x[at_upper] = upper[at_upper]
            Z: np.ndarray | None = self._eye[:, ~fixed]
        else:
            Z = None  # the identity
        rank_tol = self.settings.rank_tol
        factors: list[tuple[np.ndarray, np.ndarray, np.ndarray] | None] = []
        for A, b in levels:
            r = n if Z is None else Z.shape[1]
            if r == 0:
                factors.append(None)
                continue
            M = A if Z is None else A @ Z
            rhs = b - A @ x
            m = M.shape[0]
            packed, pivots, tau, _, info = lapack.dgeqp3(M.T)
            if info != 0:
                raise np.linalg.LinAlgError(f"dgeqp3 failed with info {info}")
            diagonal = np.abs(packed.diagonal())
            row_scale = float(np.sqrt(np.einsum("ij,ij->i", A, A).max()))
            threshold = rank_tol * max(float(diagonal[0]), 1.0, row_scale)  # as _Factor
            k = int(np.count_nonzero(diagonal > threshold))
            if k == 0:
                factors.append(None)
                continue
            if m < r:
                square = np.zeros((r, r), order="F")
                square[:, :m] = packed
                Q = lapack.dorgqr(square, np.concatenate([tau, np.zeros(r - m)]))[0]
            else:
                Q = lapack.dorgqr(packed[:, :r], tau)[0]
            perm = pivots[:k] - 1
            permuted = rhs[pivots - 1]
            if m == k:
                y, info = lapack.dtrtrs(packed[:k, :k], permuted, lower=0, trans=1)
            else:
                y, info = lapack.dgels(np.triu(packed[:k]).T, permuted[:, None])[1:]
                y = y[:k, 0]
            if info != 0:
                raise np.linalg.LinAlgError(f"triangular/least-squares solve failed ({info})")
            if Z is None:
                U, Z = Q[:, :k], Q[:, k:]
            else:
                ZQ = Z @ Q
                U, Z = ZQ[:, :k], ZQ[:, k:]
            x += U @ y
            factors.append((U, packed[:k, :k], A[perm]))
        if Z is None:
            x = np.zeros(n)  # no level constrains anything: the minimum-norm point
        elif Z.shape[1]:
            x -= Z @ (Z.T @ x)
        return x, factors

    def _wrong_signs(self, levels, x, factors, at_lower, at_upper, fixed, lower, upper):
        """Fixed bounds whose multiplier has the wrong sign at some level (bool (n,)).

        Returns ``None`` if the multipliers are inconsistent (stationarity on the free
        variables fails: a degenerate case this certificate does not handle).
        """
        count = len(levels)
        P = np.empty((self.n, count + 1))
        for k, (A, b) in enumerate(levels):
            P[:, k] = A.T @ (A @ x - b)
        P[:, count] = x  # gradient of the final minimum-norm term ½‖x‖²
        scale = np.maximum(np.abs(P).max(axis=0), 1.0)
        for j in range(count - 1, -1, -1):
            factor = factors[j]
            if factor is None:
                continue
            U, R, rows = factor
            tail = P[:, j + 1 :]
            projected = U.T @ tail
            weights = np.empty_like(projected)
            for column in range(projected.shape[1]):  # single RHS: see _one_shot
                weights[:, column], info = lapack.dtrtrs(R, projected[:, column], lower=0, trans=0)
                if info != 0:
                    return None
            tail -= rows.T @ weights
        tol = DUAL_TOL * np.maximum(scale, np.abs(P).max(axis=0))
        if np.any(np.abs(P[~fixed]) > tol):
            return None
        tight = fixed & (upper - lower <= self.settings.freeze_tol)  # an equality: any sign
        gradient = P[fixed]
        bad = at_lower[fixed, None] & (gradient < -tol)
        bad |= at_upper[fixed, None] & (gradient > tol)
        bad &= ~tight[fixed, None]
        columns = np.flatnonzero(bad.any(axis=0))
        wrong = np.zeros(self.n, dtype=bool)
        if columns.size == 0:
            return wrong
        first = int(columns[0])
        if first > 0 and self._full_rank([A for A, _ in levels[:first]]):
            return wrong  # levels < first leave a single point: deeper columns are moot
        wrong[fixed] = bad[:, first]  # release the bounds the highest failing level pushes off
        return wrong

    def _full_rank(self, blocks: list[np.ndarray]) -> bool:
        """True if the stacked rows have full column rank n (their optimal set is a point)."""
        rows = np.vstack(blocks)
        if rows.shape[0] < self.n:
            return False
        diagonal = np.abs(lapack.dgeqp3(rows)[0].diagonal())
        return bool(diagonal[-1] > self.settings.rank_tol * max(float(diagonal[0]), 1.0))
