"""Backends of :mod:`sot.hqp`, selectable by name (see :func:`make_backend`)."""

from __future__ import annotations

import qpsolvers

from sot.errors import UnknownBackendError
from sot.hqp.backends.base import Backend, BackendOutput
from sot.hqp.backends.daqp_backend import DaqpBackend
from sot.hqp.backends.nullspace_backend import NullspaceBackend
from sot.hqp.backends.proxsuite_backend import make_proxsuite_backend
from sot.hqp.backends.qpsolvers_backend import make_qpsolvers_backend
from sot.hqp.settings import HQPSettings

#: Names accepted by :func:`make_backend` (plus ``"qpsolvers:<solver>"``).
BACKEND_NAMES = ("daqp", "proxsuite", "nullspace")
QPSOLVERS_PREFIX = "qpsolvers:"


def make_backend(name: str, n: int, settings: HQPSettings) -> Backend:
    """Instantiate the backend called ``name`` for ``n`` variables.

    Args:
        name: ``"daqp"``, ``"proxsuite"``, ``"nullspace"`` or ``"qpsolvers:<solver>"``.
        n: Number of variables.
        settings: Tolerances.

    Returns:
        The backend.

    Raises:
        UnknownBackendError: If the name is unknown (the message lists the known ones).
    """
    if name == "daqp":
        return DaqpBackend(n, settings)
    if name == "proxsuite":
        return make_proxsuite_backend(n, settings)
    if name == "nullspace":
        return NullspaceBackend(n, settings)
    if name.startswith(QPSOLVERS_PREFIX):
        return make_qpsolvers_backend(name[len(QPSOLVERS_PREFIX) :], n, settings)
    raise UnknownBackendError(
        f"unknown HQP backend {name!r}; known: 'auto', "
        + ", ".join(repr(b) for b in BACKEND_NAMES)
        + ", 'qpsolvers:<solver>' with <solver> in "
        + str(sorted(qpsolvers.available_solvers))
    )


__all__ = ["BACKEND_NAMES", "Backend", "BackendOutput", "make_backend"]
