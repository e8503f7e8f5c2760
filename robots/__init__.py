"""Humanoid robot models behind one robot-agnostic API.

Example:
    >>> from robots import load_robot
    >>> robot = load_robot("hrp2")
    >>> q = robot.half_sitting()  # (37,), soles flat on z = 0
"""

from robots.registry import known_robots, load_robot
from robots.robot import Robot, RobotFrames, SoleBounds

__all__ = ["Robot", "RobotFrames", "SoleBounds", "known_robots", "load_robot"]
