"""Lexicographic optimality of sot.hqp against the independent reference of hqp_reference.py.

Seeded random hierarchies: n up to 60, 2–5 levels, with rank-deficient, conflicting (duplicated
rows with other targets) and empty levels, one- and two-sided inequalities that bind, and hard
bounds. Every level's optimal violation must match the reference's.
"""

from __future__ import annotations

import numpy as np
import pytest
from hqp_reference import reference_solve
from hypothesis import given, settings
from hypothesis import strategies as st

from sot.hqp import Level, solve

SEEDS = range(260)
#: Hierarchies the reference cannot certify are not compared: those where it fails (on some
#: near-degenerate vertices), and ill-conditioned ones, whose level costs move by more than
#: CONDITION_TOL (relative) when the freeze tolerance goes from 1e-9 to 1e-8, so that no solver
#: working in double precision can be held to 1e-6 on them. At least MIN_VERIFIED remain.
MIN_VERIFIED = 200
CONDITION_TOL = 1e-7
#: Relative agreement of each level cost. proxqp is iterative (stops at eps_abs = 1e-10 on its
#: KKT residual) and daqp's hierarchical mode softens each level with rho_soft = 1e-6, so both
#: are held to 1e-5; the active-set cascades to 1e-6.
BACKEND_TOLERANCE = {"cascade": 1e-6, "quadprog": 1e-6, "daqp": 1e-5, "proxsuite": 1e-5}


def random_hierarchy(rng: np.random.Generator):
    n = int(rng.integers(2, 61)) if rng.random() < 0.3 else int(rng.integers(2, 16))
    levels = []
    for k in range(int(rng.integers(2, 6))):
        if rng.random() < 0.1:
            levels.append(Level(name=f"empty{k}"))
            continue
        m = int(rng.integers(0, n + 2))
        p = int(rng.integers(0, max(1, n // 2) + 1))
        A = rng.normal(size=(m, n))
        if m > 1 and rng.random() < 0.4:  # rank-deficient
            r = int(rng.integers(1, m))
            A = rng.normal(size=(m, r)) @ rng.normal(size=(r, n))
        if m > 1 and rng.random() < 0.3:  # the same row twice with two targets: a conflict
            A[-1] = A[0]
        centre = rng.normal(size=p)
        lower = centre - rng.uniform(0, 1, p)
        upper = centre + rng.uniform(0, 1, p)
        lower[rng.random(p) < 0.2] = -np.inf
        upper[rng.random(p) < 0.2] = np.inf
        levels.append(
            Level(
                A=A if m else None,
                b=rng.normal(size=m) if m else None,
                C=rng.normal(size=(p, n)) if p else None,
                lower=lower if p else None,
                upper=upper if p else None,
                name=f"L{k}",
            )
        )
    lower = -rng.uniform(0.2, 2, n)
    upper = rng.uniform(0.2, 2, n)
    lower[rng.random(n) < 0.2] = -np.inf
    upper[rng.random(n) < 0.2] = np.inf
    return levels, lower, upper, n


@pytest.fixture(scope="module")
def cases():
    verified = []
    for seed in SEEDS:
        levels, lower, upper, n = random_hierarchy(np.random.default_rng(seed))
        try:
            _, costs = reference_solve(levels, lower, upper, n, widen=1e-9)
            _, looser = reference_solve(levels, lower, upper, n, widen=1e-8)
        except ValueError:
            costs = None
        else:
            shift = max(abs(a - b) / max(1.0, a) for a, b in zip(costs, looser, strict=True))
            if shift > CONDITION_TOL:
                costs = None
        verified.append((seed, levels, lower, upper, costs))
    return verified


def test_reference_covers_enough_hierarchies(cases) -> None:
    assert sum(costs is not None for *_, costs in cases) >= MIN_VERIFIED


def check_against_reference(cases, backend: str) -> None:
    tolerance = BACKEND_TOLERANCE[backend]
    active_inequalities = 0
    for seed, levels, lower, upper, costs in cases:
        solution = solve(levels, lower, upper, backend=backend)
        assert np.all(np.isfinite(solution.x)), f"seed {seed}"
        assert np.all(solution.x >= lower - 1e-8) and np.all(solution.x <= upper + 1e-8)
        if costs is None:
            continue
        for k, (result, expected) in enumerate(zip(solution.levels, costs, strict=True)):
            assert abs(result.cost - expected) <= tolerance * max(1.0, expected), (
                f"seed {seed}, level {k}: cost {result.cost:.9g}, reference {expected:.9g}"
            )
            active_inequalities += int(np.count_nonzero(result.active))
    assert active_inequalities > 50  # the sweep exercises binding inequalities


@pytest.mark.parametrize("backend", ["cascade", "quadprog", "daqp"])
def test_level_costs_match_reference(cases, backend: str) -> None:
    check_against_reference(cases, backend)


def test_proxsuite_cascade_matches_reference_on_a_subset(cases) -> None:
    """proxqp (iterative) is much slower than the active-set cascades: 60 seeds here."""
    check_against_reference(cases[:60], "proxsuite")


@pytest.mark.slow
def test_proxsuite_cascade_matches_reference(cases) -> None:
    check_against_reference(cases, "proxsuite")


def test_lower_level_never_changes_higher_costs(cases) -> None:
    for seed, levels, lower, upper, _ in cases[:80]:
        full = solve(levels, lower, upper)
        for depth in range(1, len(levels)):
            partial = solve(levels[:depth], lower, upper)
            for k in range(depth):
                assert full.levels[k].cost == pytest.approx(
                    partial.levels[k].cost, rel=1e-6, abs=1e-8
                ), f"seed {seed}: level {k} changed when level {depth} was added"


@settings(max_examples=40, deadline=None)
@given(st.integers(min_value=0, max_value=10_000))
def test_solution_is_minimum_norm_when_levels_leave_freedom(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 12))
    m = int(rng.integers(1, n))
    A = rng.normal(size=(m, n))
    b = rng.normal(size=m)
    solution = solve([Level(A=A, b=b)])
    expected = np.linalg.pinv(A) @ b  # minimum-norm solution of a consistent system
    np.testing.assert_allclose(solution.x, expected, atol=1e-8)
