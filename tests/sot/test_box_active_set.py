"""The warm-started box active set's one-shot certificate: it must release wrong-sign bounds,
add violated ones, and agree with the QP cascade it short-cuts."""

from __future__ import annotations

import numpy as np
import pytest

from sot.hqp import Level
from sot.hqp.backends.box_active_set import BoxActiveSet
from sot.hqp.backends.reduced_cascade import ReducedCascadeBackend
from sot.hqp.backends.subsolvers import QuadprogSubSolver
from sot.hqp.problem import build_problem
from sot.hqp.settings import HQPSettings

SETTINGS = HQPSettings()


def _reference(problem) -> np.ndarray:
    """The general cascade with level QPs (quadprog; no box active set)."""
    backend = ReducedCascadeBackend(problem.n, SETTINGS, QuadprogSubSolver(SETTINGS))
    output = backend.solve(problem)
    assert output.failed_level is None, output.message
    return output.x


def _ik_like(seed: int, n: int = 8, filling: bool = True):
    """Two levels of task rows above a posture that fills the space (or none), tight bounds."""
    rng = np.random.default_rng(seed)
    levels = [
        Level(A=rng.normal(size=(2, n)), b=rng.normal(size=2), name="contact"),
        Level(A=rng.normal(size=(1, n)), b=rng.normal(size=1), name="com"),
    ]
    if filling:
        posture = np.eye(n)[2:]  # the first two dofs (a "base") are not in the posture
        levels.append(Level(A=posture, b=rng.normal(size=n - 2), name="posture"))
    lower = -rng.uniform(0.1, 0.6, n)
    upper = rng.uniform(0.1, 0.6, n)
    return build_problem(levels, lower, upper, n)


@pytest.mark.parametrize("filling", [True, False])
@pytest.mark.parametrize("seed", range(12))
def test_any_warm_start_is_corrected_to_the_cascade_optimum(seed: int, filling: bool) -> None:
    problem = _ik_like(seed, filling=filling)
    expected = _reference(problem)
    rng = np.random.default_rng(100 + seed)
    for _ in range(6):  # random warm starts: wrong bounds must be released, missing ones added
        box = BoxActiveSet(problem.n, SETTINGS)
        box.at_lower = rng.random(problem.n) < 0.15
        box.at_upper = ~box.at_lower & (rng.random(problem.n) < 0.15)
        x = box.solve(problem)
        if x is None:
            continue  # not certified: the caller runs the cascade (never a wrong answer)
        assert np.all(x >= problem.lower - 1e-9) and np.all(x <= problem.upper + 1e-9)
        np.testing.assert_allclose(x, expected, atol=1e-7)


def test_a_wrong_sign_bound_is_released() -> None:
    """Posture target inside the box, warm start pinning a dof on its upper bound: the
    posture pulls it off the bound (a wrong-sign multiplier), so the bound must be released."""
    n = 4
    levels = [
        Level(A=np.array([[1.0, 1.0, 0.0, 0.0]]), b=np.array([0.1]), name="task"),
        Level(A=np.eye(n)[1:], b=np.array([0.0, 0.05, -0.05]), name="posture"),
    ]
    problem = build_problem(levels, -np.full(n, 0.5), np.full(n, 0.5), n)
    box = BoxActiveSet(n, SETTINGS)
    box.at_upper = np.array([False, False, True, False])  # dof 2 pinned at +0.5
    x = box.solve(problem)
    assert x is not None
    np.testing.assert_allclose(x, [0.1, 0.0, 0.05, -0.05], atol=1e-12)
    assert not box.at_upper.any() and not box.at_lower.any()
    assert box.iterations == 2  # one release, then the certified unconstrained optimum


def test_a_bound_pushed_against_is_kept() -> None:
    """Posture target beyond the bound: the bound binds with the right sign and stays."""
    n = 4
    levels = [
        Level(A=np.array([[1.0, 1.0, 0.0, 0.0]]), b=np.array([0.1]), name="task"),
        Level(A=np.eye(n)[1:], b=np.array([0.0, 0.9, -0.05]), name="posture"),
    ]
    problem = build_problem(levels, -np.full(n, 0.5), np.full(n, 0.5), n)
    box = BoxActiveSet(n, SETTINGS)
    box.at_upper = np.array([False, False, True, False])
    x = box.solve(problem)
    assert x is not None
    np.testing.assert_allclose(x, [0.1, 0.0, 0.5, -0.05], atol=1e-12)
    assert box.at_upper.tolist() == [False, False, True, False]
    assert box.iterations == 1
    np.testing.assert_allclose(x, _reference(problem), atol=1e-8)
