"""Vectorized SE(2) matrices on the floor plane, and their lift to / projection from SE(3).

An SE(2) element is a (3, 3) homogeneous matrix ``[[R, p], [0, 0, 1]]`` (R a planar rotation,
p (2,) [m]); batches are (..., 3, 3). The lift to SE(3) rotates about the world z axis and
translates in x, y only; the projection of an SE(3) pose keeps x, y and the yaw of its x axis
(z, roll and pitch are dropped), the paper's "x, y, yaw" part of a pose.
"""

from __future__ import annotations

import numpy as np

from walking.geometry2d import wrap_angle


def se2_from_xyyaw(xyyaw: np.ndarray) -> np.ndarray:
    """SE(2) matrices (..., 3, 3) of poses (..., 3) (x [m], y [m], yaw [rad])."""
    pose = np.asarray(xyyaw, dtype=float)
    out = np.zeros((*pose.shape[:-1], 3, 3))
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = c, -s, s, c
    out[..., 0, 2], out[..., 1, 2] = pose[..., 0], pose[..., 1]
    out[..., 2, 2] = 1.0
    return out


def xyyaw_from_se2(matrix: np.ndarray) -> np.ndarray:
    """Poses (..., 3) (x [m], y [m], yaw [rad]) of SE(2) matrices (..., 3, 3)."""
    m = np.asarray(matrix, dtype=float)
    yaw = np.arctan2(m[..., 1, 0], m[..., 0, 0])
    return np.stack([m[..., 0, 2], m[..., 1, 2], yaw], axis=-1)


def se2_from_se3(transform: np.ndarray) -> np.ndarray:
    """Floor projection (..., 3, 3) of SE(3) transforms (..., 4, 4): x, y and the heading."""
    t = np.asarray(transform, dtype=float)
    yaw = np.arctan2(t[..., 1, 0], t[..., 0, 0])
    return se2_from_xyyaw(np.stack([t[..., 0, 3], t[..., 1, 3], yaw], axis=-1))


def se3_from_se2(matrix: np.ndarray) -> np.ndarray:
    """Lift (..., 4, 4) of SE(2) matrices (..., 3, 3): rotation about z, translation in x, y."""
    m = np.asarray(matrix, dtype=float)
    out = np.zeros((*m.shape[:-2], 4, 4))
    out[..., :2, :2] = m[..., :2, :2]
    out[..., :2, 3] = m[..., :2, 2]
    out[..., 2, 2] = 1.0
    out[..., 3, 3] = 1.0
    return out


def se2_inverse(matrix: np.ndarray) -> np.ndarray:
    """Inverse (..., 3, 3) of SE(2) matrices (..., 3, 3)."""
    m = np.asarray(matrix, dtype=float)
    out = np.zeros_like(m)
    rotation_t = np.swapaxes(m[..., :2, :2], -1, -2)
    out[..., :2, :2] = rotation_t
    out[..., :2, 2] = -np.einsum("...ij,...j->...i", rotation_t, m[..., :2, 2])
    out[..., 2, 2] = 1.0
    return out


def _v_matrix_terms(angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(sin a / a, (1 - cos a) / a) with their series near 0."""
    small = np.abs(angle) < 1e-6
    safe = np.where(small, 1.0, angle)
    a = np.where(small, 1.0 - angle**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, angle / 2.0 - angle**3 / 24.0, (1.0 - np.cos(safe)) / safe)
    return a, b


def se2_log(matrix: np.ndarray) -> np.ndarray:
    """Twists (..., 3) (v_x [m], v_y [m], omega [rad]) with exp(twist) = matrix."""
    m = np.asarray(matrix, dtype=float)
    angle = np.arctan2(m[..., 1, 0], m[..., 0, 0])
    a, b = _v_matrix_terms(angle)
    det = a * a + b * b
    p = m[..., :2, 2]
    vx = (a * p[..., 0] + b * p[..., 1]) / det
    vy = (-b * p[..., 0] + a * p[..., 1]) / det
    return np.stack([vx, vy, angle], axis=-1)


def se2_exp(twist: np.ndarray) -> np.ndarray:
    """SE(2) matrices (..., 3, 3) of twists (..., 3) (v_x [m], v_y [m], omega [rad])."""
    xi = np.asarray(twist, dtype=float)
    angle = xi[..., 2]
    a, b = _v_matrix_terms(angle)
    x = a * xi[..., 0] - b * xi[..., 1]
    y = b * xi[..., 0] + a * xi[..., 1]
    return se2_from_xyyaw(np.stack([x, y, wrap_angle(angle)], axis=-1))


def apply_se2_to_points(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points (..., 2) [m] moved by SE(2) matrices (..., 3, 3) (broadcast)."""
    m = np.asarray(matrix, dtype=float)
    return np.einsum("...ij,...j->...i", m[..., :2, :2], points) + m[..., :2, 2]
