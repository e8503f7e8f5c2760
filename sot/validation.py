"""Input validation helpers shared by ``sot`` and ``tasks``: shape and finiteness checks.

They raise :mod:`sot.errors` exceptions carrying the name of the offending argument and the
expected shape, instead of ``assert`` statements that vanish under ``python -O``.
"""

from __future__ import annotations

import math

import numpy as np

from sot.errors import NonFiniteError, ShapeError


def as_finite_array(value: object, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """Convert ``value`` to a float64 array of the given shape and check that it is finite.

    Args:
        value: Anything ``np.asarray`` accepts.
        name: Name of the argument, used in error messages.
        shape: Expected shape; ``None`` entries accept any size along that axis.

    Returns:
        The value as a float64 numpy array.

    Raises:
        ShapeError: If the shape does not match.
        NonFiniteError: If the array holds NaN or inf.
    """
    if (
        type(value) is np.ndarray
        and value.dtype == np.float64
        and value.shape == shape
        and math.isfinite(value.sum())
    ):
        return value  # fast path of the control loop: the sum is finite only if every entry is
    array = np.asarray(value, dtype=float)
    if array.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(array.shape, shape, strict=True)
    ):
        parts = ["any" if s is None else str(s) for s in shape]
        expected = "(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")"
        raise ShapeError(
            f"{name} has shape {array.shape}, expected {expected}; pass an array of that shape"
        )
    if not np.all(np.isfinite(array)):
        bad = np.flatnonzero(~np.isfinite(array.ravel()))
        raise NonFiniteError(
            f"{name} holds {bad.size} non-finite value(s) (first at flat index {bad[0]}); "
            "pass finite numbers"
        )
    return array
