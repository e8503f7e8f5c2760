"""Entry points: :class:`HQPSolver` (persistent workspaces, warm starts) and :func:`solve`.

Backend choice (``backend=`` argument):

* ``"auto"`` (default) = ``"cascade"``: the reduced cascade with daqp as the dense sub-solver
  (least-squares fast path per level, a QP only where inequalities or bounds bind), preceded
  for equality-only hierarchies by the warm-started box active set
  (:mod:`sot.hqp.backends.box_active_set`). Measured with ``bench/hqp_backends.py`` (n = 36,
  4 levels of 12/3/9/30 rows, bounds active in every problem, unrelated problems), medians in
  one run on this loaded 2-core machine: auto 742 µs, quadprog cascade 984 µs, daqp
  hierarchical 1246 µs, proxqp cascade 3620 µs; on consecutive IK ticks the box active set
  certifies 925 of 1000 ticks without a QP (``bench/ik_vs_pink.py``).
* ``"daqp"``: daqp's native hierarchical mode, one call (fallback: cascade, then quadprog).
* ``"proxsuite"``: the cascade with proxqp, live per-level workspaces warm-started from their
  last result (fallback: quadprog, cascade).
* ``"quadprog"``: the cascade with quadprog (fallback: cascade, proxsuite).
* ``"qpsolvers:<solver>"``: the cascade through qpsolvers (fallback: cascade).

A backend whose answer fails the checks (status, finiteness, constraint residuals) never makes
the call raise: the next backend of the chain runs and the solution is marked DEGRADED, the
failing level's message saying why.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from sot.blas import single_threaded
from sot.errors import ShapeError, UnknownBackendError
from sot.hqp.backends import BACKEND_NAMES, Backend, BackendOutput, make_backend
from sot.hqp.backends.base import start_point
from sot.hqp.level import Level
from sot.hqp.problem import Problem, WeightedLevel, build_problem, normalized
from sot.hqp.settings import HQPSettings
from sot.hqp.solution import (
    HQPSolution,
    LazyLevelResults,
    LevelResult,
    SolveStatus,
    evaluate_level,
)

#: Backends tried in order for each name: on a backend failure the next one reruns the solve.
_CHAINS: dict[str, tuple[str, ...]] = {
    "auto": ("cascade", "quadprog", "proxsuite"),
    "cascade": ("cascade", "quadprog", "proxsuite"),
    "proxsuite": ("proxsuite", "quadprog", "cascade"),
    "quadprog": ("quadprog", "cascade", "proxsuite"),
    "daqp": ("daqp", "cascade", "quadprog"),
}


_NO_ROWS = np.zeros(0, dtype=int)
_NO_ROWS.setflags(write=False)


def _chain(backend: str) -> tuple[str, ...]:
    """Backends tried in order for the name ``backend``."""
    if backend in _CHAINS:
        return _CHAINS[backend]
    if backend.startswith("qpsolvers:"):
        return (backend, "cascade")
    raise UnknownBackendError(
        f"unknown HQP backend {backend!r}; known: 'auto', "
        + ", ".join(repr(b) for b in BACKEND_NAMES)
        + ", 'qpsolvers:<solver>'"
    )


class HQPSolver:
    """Lexicographic QP solver for ``n`` variables that keeps backend workspaces between calls.

    Args:
        n: Number of variables.
        backend: Backend name (see the module docstring); unknown names raise
            :class:`~sot.errors.UnknownBackendError` listing the known ones.
        settings: Tolerances; defaults to :class:`HQPSettings()`.
    """

    def __init__(self, n: int, backend: str = "auto", settings: HQPSettings | None = None) -> None:
        """Validate the backend name and prepare the (lazily created) backends."""
        if int(n) != n or n < 1:
            raise ShapeError(
                f"number of variables n={n!r}, expected a positive integer; pass the size of x "
                "(model.nv for a stack)"
            )
        self.n = int(n)
        self.backend = backend
        self.settings = settings or HQPSettings()
        self._names = _chain(backend)
        self._backends: dict[str, Backend] = {self._names[0]: self._make(self._names[0])}

    def _make(self, name: str) -> Backend:
        """Instantiate one backend of the chain."""
        return make_backend(name, self.n, self.settings)

    def _get(self, name: str) -> Backend:
        """The backend ``name``, created on first use and kept afterwards."""
        if name not in self._backends:
            self._backends[name] = self._make(name)
        return self._backends[name]

    def solve(
        self,
        levels: Sequence[Level],
        lower: object = None,
        upper: object = None,
    ) -> HQPSolution:
        """Solve the hierarchy ``levels`` (highest priority first) under hard bounds.

        Args:
            levels: The levels; any may be empty.
            lower: (n,) hard lower bounds on x, ``None`` for unbounded; ``-inf`` allowed.
            upper: (n,) hard upper bounds on x, ``None`` for unbounded; ``+inf`` allowed.

        Returns:
            The :class:`HQPSolution`; ``x`` is always finite and within the bounds.

        Raises:
            InfeasibleBoundsError: If ``lower > upper`` somewhere (the indices are named).
            ShapeError, NonFiniteError: On malformed inputs.
        """
        start = time.perf_counter()
        return self._solve(levels, build_problem(levels, lower, upper, self.n), start)

    def solve_validated(
        self,
        levels: Sequence[Level],
        lower: np.ndarray,
        upper: np.ndarray,
        stacked: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> HQPSolution:
        """:meth:`solve` for inputs the caller has validated (the stack, every tick).

        Preconditions, not checked here: every level is unit-weighted and built by
        :meth:`Level.from_checked` with ``n`` columns; ``lower`` and ``upper`` are float64
        (n,), free of NaN, ``lower <= upper``, ``lower < inf`` and ``upper > -inf``;
        ``stacked``, if given, is every level's ``(A, b)`` stacked in order.
        """
        start = time.perf_counter()
        weighted = []
        inequalities = False
        for level in levels:
            if level.C.shape[0]:  # drop the rows unbounded on both sides, as build_problem does
                inequalities = True
                kept = np.flatnonzero(np.isfinite(level.lower) | np.isfinite(level.upper))
                C, lo, up = level.C[kept], level.lower[kept], level.upper[kept]
            else:
                kept, C, lo, up = _NO_ROWS, level.C, level.lower, level.upper
            weighted.append(WeightedLevel(level.A, level.b, C, lo, up, kept, level.name))
        if stacked is not None and stacked[0].shape[0]:
            # badly scaled levels (rows far from unit norm) are normalized as build_problem does;
            # one row-norm pass over the stacked rows spots them
            squared = np.einsum("ij,ij->i", stacked[0], stacked[0])
            if inequalities or not (squared.min() >= 1e-6 and squared.max() <= 1e6):  # RANGE²
                weighted, stacked = [normalized(w) for w in weighted], None
        else:
            weighted = [normalized(w) for w in weighted]
        problem = Problem(self.n, lower, upper, tuple(weighted), stacked)
        return self._solve(levels, problem, start)

    def solve_stacked(
        self,
        A: np.ndarray,
        b: np.ndarray,
        offsets: tuple[int, ...],
        lower: np.ndarray,
        upper: np.ndarray,
        make_levels: Callable[[], Sequence[Level]],
        well_scaled: bool,
    ) -> HQPSolution:
        """:meth:`solve_validated` for an equality-only hierarchy held in one buffer.

        The stack's hot path. Level k is rows ``offsets[k]:offsets[k + 1]`` (every level
        non-empty) of ``A`` (m, n) and ``b`` (m,), unit-weighted and finite; ``lower`` and
        ``upper`` as in :meth:`solve_validated`; ``well_scaled`` tells that every squared row
        norm lies in [1e-6, 1e6] (no level needs normalizing). The primary backend's warm
        box active set runs on the buffer first; when it certifies the optimum no
        :class:`Level` or :class:`Problem` is made, and ``make_levels()`` (the same hierarchy
        as :class:`Level` views of the buffer) is called only if the per-level results are
        read. Otherwise the levels go through :meth:`solve_validated`, with the same
        fallbacks and checks.
        """
        start = time.perf_counter()
        backend = self._backends[self._names[0]]
        solve_rows = getattr(backend, "solve_rows", None)
        if well_scaled and solve_rows is not None:
            with single_threaded():
                certified = solve_rows(A, b, offsets, lower, upper)
            if certified is not None:
                x, iterations = certified
                count = len(offsets) - 1
                return HQPSolution(
                    x=x,
                    status=SolveStatus.OPTIMAL,
                    levels=LazyLevelResults(
                        count, lambda: self._results(tuple(make_levels()), x, None, "", [])
                    ),
                    backend=self._names[0],
                    iterations=iterations,
                    solve_time_s=time.perf_counter() - start,
                )
        return self.solve_validated(make_levels(), lower, upper, (A, b))

    def _solve(self, levels: Sequence[Level], problem: Problem, start: float) -> HQPSolution:
        """Run the backend chain on a validated problem and wrap the answer."""
        best: BackendOutput | None = None
        used: list[str] = []
        failures: list[str] = []
        with single_threaded():  # tiny matrices: BLAS threads only add latency (sot.blas)
            for name in self._names:
                output = self._get(name).solve(problem)
                if not output.applicable:
                    continue
                used.append(name)
                if output.failed_level is None:
                    best = output
                    break
                failures.append(output.message)
                if best is None or (best.failed_level or 0) < output.failed_level:
                    best = output
        if best is None:  # unreachable with the chains above; kept as a safe best effort
            best = BackendOutput(x=start_point(problem), failed_level=0, message="no backend ran")
        x, failed = best.x, best.failed_level
        if failures or failed is not None:  # a best effort: make sure it keeps the hard bounds
            x = np.clip(np.nan_to_num(np.asarray(x, dtype=float)), problem.lower, problem.upper)
        if levels and failed == 0:
            status = SolveStatus.FAILED  # every level failed
        elif failures or (failed is not None and failed < len(levels)):
            status = SolveStatus.DEGRADED
        else:
            status = SolveStatus.OPTIMAL
        levels = tuple(levels)
        return HQPSolution(
            x=x,
            status=status,
            levels=LazyLevelResults(
                len(levels), lambda: self._results(levels, x, failed, best.message, failures)
            ),
            backend="->".join(used),
            iterations=best.iterations,
            solve_time_s=time.perf_counter() - start,
        )

    def _results(
        self,
        levels: Sequence[Level],
        x: np.ndarray,
        failed_level: int | None,
        failure_message: str,
        failures: list[str],
    ) -> tuple[LevelResult, ...]:
        """Evaluate every level at the chosen point, marking failed levels."""
        note = "; ".join(failures)
        results = []
        for k, level in enumerate(levels):
            failed = failed_level is not None and k >= failed_level
            message = (note or failure_message or "backend failure") if failed else None
            result = evaluate_level(level, x, self.settings, failed_message=message)
            if failures and not failed and k == 0:
                result = LevelResult(
                    **{**result.__dict__, "message": (result.message + " " + note).strip()}
                )
            results.append(result)
        return tuple(results)


def _infer_n(levels: Sequence[Level], lower: object, upper: object) -> int:
    """Number of variables from the first non-empty level or the bounds."""
    for level in levels:
        if isinstance(level, Level) and not level.is_empty:
            return level.n
        if isinstance(level, Level) and level.n:
            return level.n
    for bound in (lower, upper):
        if bound is not None:
            return int(np.asarray(bound).shape[0]) if np.ndim(bound) == 1 else 0
    raise ShapeError(
        "cannot infer the number of variables: every level is empty and no bound is given; "
        "use HQPSolver(n) or pass lower/upper of shape (n,)"
    )


def solve(
    levels: Sequence[Level],
    lower: object = None,
    upper: object = None,
    backend: str = "auto",
    settings: HQPSettings | None = None,
) -> HQPSolution:
    """One-shot lexicographic solve (no warm start); see :class:`HQPSolver` and the module doc.

    ``"auto"`` is the measured default: the reduced cascade (see the module doc for the table).

    Args:
        levels: Levels, highest priority first.
        lower: (n,) hard lower bounds or ``None``.
        upper: (n,) hard upper bounds or ``None``.
        backend: Backend name.
        settings: Tolerances.

    Returns:
        The :class:`HQPSolution`.

    Raises:
        InfeasibleBoundsError, ShapeError, NonFiniteError, UnknownBackendError.
    """
    n = _infer_n(levels, lower, upper)
    return HQPSolver(n, backend=backend, settings=settings).solve(levels, lower, upper)
