"""sot: hierarchical quadratic-programming inverse kinematics (a stack of tasks).

``sot.hqp`` is the pure linear-algebra lexicographic solver; ``sot.Stack`` turns tasks from the
``tasks`` package into hierarchical QPs and solves them tick after tick.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from sot.stack import Stack, StackProblem, StackSolution, TaskSlot

__all__ = ["Stack", "StackProblem", "StackSolution", "TaskSlot"]


def __getattr__(name: str) -> Any:
    # Lazy import: ``sot.stack`` depends on ``tasks``, which depends on ``sot.validation``.
    if name in __all__:
        from sot import stack

        return getattr(stack, name)
    raise AttributeError(f"module 'sot' has no attribute {name!r}")
