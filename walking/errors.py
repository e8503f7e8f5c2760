"""Exception tree of the ``walking`` package."""

from __future__ import annotations


class WalkingError(Exception):
    """Base class of every error raised by the ``walking`` package."""


class ParameterError(WalkingError, ValueError):
    """A walking parameter is invalid or inconsistent; the message names it."""


class PlanningError(WalkingError, RuntimeError):
    """The footstep planner found no feasible plan (unreachable goal, goal in an obstacle...)."""
