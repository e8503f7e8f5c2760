"""Interface shared by the lexicographic QP backends, and checks applied to what they return."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from sot.hqp.problem import Problem
from sot.hqp.settings import HQPSettings


@dataclass(frozen=True)
class BackendOutput:
    """What a backend returns for one solve.

    Attributes:
        x: (n,) finite point within the hard bounds (best effort when ``failed_level`` is set).
        failed_level: Index of the first level the backend could not solve, ``None`` if all were.
        message: Why it failed (empty on success).
        iterations: Iterations reported by the underlying solver(s), ``None`` if unavailable.
        applicable: False if the backend cannot handle this problem at all (e.g. the nullspace
            fast path on a problem whose bounds become active); ``x`` is then meaningless.
    """

    x: np.ndarray
    failed_level: int | None = None
    message: str = ""
    iterations: int | None = None
    applicable: bool = True


class Backend(Protocol):
    """A lexicographic QP backend. Implementations may keep workspaces between calls."""

    name: str

    def solve(self, problem: Problem) -> BackendOutput:
        """Solve ``problem`` lexicographically; never raise on numerical failure."""
        ...


def start_point(problem: Problem) -> np.ndarray:
    """(n,) projection of the origin onto the hard bounds: the best effort when nothing solved."""
    return np.clip(np.zeros(problem.n), problem.lower, problem.upper)


def bound_violation(problem: Problem, x: np.ndarray) -> float:
    """Largest amount [variable units] by which ``x`` leaves the hard bounds (0 if inside)."""
    over = np.maximum(problem.lower - x, 0.0) + np.maximum(x - problem.upper, 0.0)
    return float(over.max(initial=0.0))


def check_point(problem: Problem, x: object, settings: HQPSettings) -> str:
    """Check a backend's point: right shape, finite, within the hard bounds.

    Args:
        problem: The problem solved.
        x: The backend's answer (anything array-like, or ``None``).
        settings: Tolerances (``feasibility_tol``).

    Returns:
        An empty string if ``x`` is acceptable, otherwise the reason it is not.
    """
    if x is None:
        return "backend returned no solution"
    x = np.asarray(x, dtype=float)
    if x.shape != (problem.n,):
        return f"backend returned shape {x.shape}, expected ({problem.n},)"
    if not np.all(np.isfinite(x)):
        return "backend returned non-finite values"
    gap = bound_violation(problem, x)
    if gap > settings.feasibility_tol:
        return f"backend solution leaves the hard bounds by {gap:.3g}"
    return ""
