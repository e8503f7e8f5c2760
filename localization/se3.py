"""Small SE(3) helpers on (4, 4) homogeneous matrices and batched rigid alignment.

Transforms follow pinocchio's ``aMb`` convention: ``world_M_camera`` maps camera-frame points into
the world frame. Rotation vectors are axis-angle [rad].
"""

from __future__ import annotations

import numpy as np


def make_transform(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """Build a (4, 4) homogeneous transform from a (3, 3) rotation and a (3,) translation [m]."""
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = translation
    return transform


def invert_transform(transform: np.ndarray) -> np.ndarray:
    """Invert a (4, 4) rigid transform (or a stack (..., 4, 4)) without a general inverse."""
    rotation_t = np.swapaxes(transform[..., :3, :3], -1, -2)
    inverse = np.zeros_like(transform)
    inverse[..., :3, :3] = rotation_t
    inverse[..., :3, 3] = -np.einsum("...ij,...j->...i", rotation_t, transform[..., :3, 3])
    inverse[..., 3, 3] = 1.0
    return inverse


def skew(vector: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrices of vectors: (..., 3) -> (..., 3, 3), so ``skew(a) @ b = a × b``."""
    x, y, z = vector[..., 0], vector[..., 1], vector[..., 2]
    zero = np.zeros_like(x)
    return np.stack(
        [
            np.stack([zero, -z, y], axis=-1),
            np.stack([z, zero, -x], axis=-1),
            np.stack([-y, x, zero], axis=-1),
        ],
        axis=-2,
    )


def rotation_from_vector(rotation_vector: np.ndarray) -> np.ndarray:
    """Rodrigues' formula: a (3,) rotation vector [rad] to a (3, 3) rotation matrix."""
    x, y, z = (float(v) for v in rotation_vector)
    angle = (x * x + y * y + z * z) ** 0.5
    axis_skew = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    if angle < 1e-12:
        return np.eye(3) + axis_skew
    axis_skew /= angle
    return np.eye(3) + np.sin(angle) * axis_skew + (1.0 - np.cos(angle)) * axis_skew @ axis_skew


def rotation_about_axis(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """Rotation of ``angle_rad`` [rad] about the unit (3,) ``axis``."""
    return rotation_from_vector(np.asarray(axis, dtype=float) * angle_rad)


def rotation_angle(rotation: np.ndarray) -> np.ndarray | float:
    """Angle [rad] of a (3, 3) rotation matrix (or of a stack (..., 3, 3))."""
    trace = np.trace(rotation, axis1=-2, axis2=-1)
    return np.arccos(np.clip((trace - 1.0) / 2.0, -1.0, 1.0))


def transform_points(transform: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a (4, 4) transform to (N, 3) points; returns (N, 3)."""
    return points @ transform[:3, :3].T + transform[:3, 3]


def kabsch_batch(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares rigid alignments ``target ≈ R source + t`` for a batch of point sets.

    Args:
        source: (H, S, 3) points of each hypothesis.
        target: (H, S, 3) corresponding points.

    Returns:
        (H, 3, 3) rotations and (H, 3) translations.
    """
    source_mean = source.mean(axis=1, keepdims=True)
    target_mean = target.mean(axis=1, keepdims=True)
    covariance = np.einsum("hsi,hsj->hij", target - target_mean, source - source_mean)
    u, _, vt = np.linalg.svd(covariance)
    det = np.linalg.det(u @ vt)
    correction = np.ones((source.shape[0], 3))
    correction[:, 2] = np.sign(det)
    rotation = (u * correction[:, None, :]) @ vt
    translation = target_mean[:, 0] - np.einsum("hij,hj->hi", rotation, source_mean[:, 0])
    return rotation, translation


def pose_errors(estimate: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """Translation [m] and rotation [rad] error between two (4, 4) ``world_M_camera`` poses."""
    delta = invert_transform(truth) @ estimate
    return float(np.linalg.norm(estimate[:3, 3] - truth[:3, 3])), float(
        rotation_angle(delta[:3, :3])
    )
