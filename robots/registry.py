"""Name -> loader registry: ``load_robot("hrp2")``, ``known_robots()``."""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from types import MappingProxyType

from robots.errors import UnknownRobotError
from robots.robot import Robot

#: Robot name -> (module, function) of its loader; imported lazily on first use.
_LOADERS: MappingProxyType[str, tuple[str, str]] = MappingProxyType(
    {
        "hrp2": ("robots.hrp2", "load"),
        "talos": ("robots.talos", "load_talos"),
    }
)


def known_robots() -> tuple[str, ...]:
    """Return the names :func:`load_robot` accepts, sorted."""
    return tuple(sorted(_LOADERS))


def load_robot(name: str) -> Robot:
    """Load a robot by name.

    Args:
        name: One of :func:`known_robots` (case-sensitive), e.g. ``"hrp2"`` or ``"talos"``.

    Returns:
        A freshly loaded robot (models are not shared between calls).

    Raises:
        UnknownRobotError: If the name is not known; the message lists the known robots.
        robots.errors.ModelFileError: If the robot's model files are missing or invalid.
    """
    if not isinstance(name, str) or name not in _LOADERS:
        raise UnknownRobotError(f"unknown robot {name!r}; known robots are {list(known_robots())}")
    module_name, function_name = _LOADERS[name]
    loader: Callable[[], Robot] = getattr(import_module(module_name), function_name)
    return loader()
