"""Levenberg–Marquardt refinement of a camera pose on the Huber-weighted reprojection error.

Minimizes ``Σ ρ(‖z_i − K (R x_i + t)‖)`` (the paper's Eq. 8 with a Huber loss ρ) by iteratively
reweighted Levenberg–Marquardt with an analytic Jacobian. 6-DoF updates are right perturbations
``world_M_camera · exp(ξ)`` with ξ = (v, ω) in the camera frame; 3-DoF updates move x, y in the
plane orthogonal to the up axis and rotate about it (z, roll and pitch stay fixed). The loop stops
as soon as a step (accepted or not) moves the reprojections by less than ``CONVERGED_STEP_PX``
(RMS), so a warm-started refinement costs two or three iterations. The covariance
``σ² (JᵀWJ)⁻¹`` is in the local frame, ordered (x, y, z, rx, ry, rz).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np

from localization.camera import RectifiedStereo

if TYPE_CHECKING:
    from localization.pose import PoseParams

CONVERGED_STEP_PX = 1e-3  # [px] RMS reprojection change of a step below which LM stops
SINGULAR_VARIANCE = 1e6  # [m², rad²] covariance diagonal when the normal matrix is singular


def plane_basis(up: np.ndarray) -> np.ndarray:
    """(3, 2) orthonormal basis (b1, b2) of the plane orthogonal to ``up`` with b1 × b2 = up."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    b1 = helper - up * (helper @ up)
    b1 /= np.linalg.norm(b1)
    b2 = np.cross(up, b1)
    return np.stack([b1, b2], axis=1)


def _residual(
    transform: np.ndarray, points_world: np.ndarray, uv: np.ndarray, stereo: RectifiedStereo
) -> tuple[np.ndarray, np.ndarray]:
    """Camera points (K, 3) [m] and residuals (K, 2) [px] under ``world_M_camera``."""
    points_camera = (points_world - transform[:3, 3]) @ transform[:3, :3]
    inv_z = 1.0 / np.maximum(points_camera[:, 2:], 1e-6)
    pixels = points_camera[:, :2] * inv_z * (stereo.fx, stereo.fy) + (stereo.cx, stereo.cy)
    return points_camera, pixels - uv


def _jacobian(
    transform: np.ndarray,
    points_camera: np.ndarray,
    points_world: np.ndarray,
    stereo: RectifiedStereo,
    up: np.ndarray | None,
    basis: np.ndarray | None,
) -> np.ndarray:
    """(K, 2, dof) Jacobian of the residuals wrt the update (6-DoF if ``up`` is None)."""
    fx, fy = stereo.fx, stereo.fy
    inv_z = 1.0 / np.maximum(points_camera[:, 2], 1e-6)
    xz, yz = points_camera[:, 0] * inv_z, points_camera[:, 1] * inv_z
    if up is None:
        jacobian = np.zeros((len(inv_z), 2, 6))
        jacobian[:, 0, 0] = -fx * inv_z
        jacobian[:, 0, 2] = fx * xz * inv_z
        jacobian[:, 0, 3] = fx * xz * yz
        jacobian[:, 0, 4] = -fx * (1.0 + xz * xz)
        jacobian[:, 0, 5] = fx * yz
        jacobian[:, 1, 1] = -fy * inv_z
        jacobian[:, 1, 2] = fy * yz * inv_z
        jacobian[:, 1, 3] = fy * (1.0 + yz * yz)
        jacobian[:, 1, 4] = -fy * xz * yz
        jacobian[:, 1, 5] = -fy * xz
        return jacobian
    rotation, translation = transform[:3, :3], transform[:3, 3]
    d_pixel = np.zeros((len(inv_z), 2, 3))
    d_pixel[:, 0, 0] = fx * inv_z
    d_pixel[:, 0, 2] = -fx * xz * inv_z
    d_pixel[:, 1, 1] = fy * inv_z
    d_pixel[:, 1, 2] = -fy * yz * inv_z
    d_point = np.empty((len(inv_z), 3, 3))
    d_point[:, :, :2] = -rotation.T @ basis
    d_point[:, :, 2] = -(np.cross(up, points_world - translation) @ rotation)
    return d_pixel @ d_point


def _apply(
    transform: np.ndarray, step: np.ndarray, up: np.ndarray | None, basis: np.ndarray | None
) -> np.ndarray:
    updated = transform.copy()
    if up is None:
        updated[:3, :3] = transform[:3, :3] @ cv2.Rodrigues(step[3:])[0]
        updated[:3, 3] = transform[:3, 3] + transform[:3, :3] @ step[:3]
    else:
        updated[:3, :3] = cv2.Rodrigues(up * step[2])[0] @ transform[:3, :3]
        updated[:3, 3] = transform[:3, 3] + basis @ step[:2]
    return updated


def _huber(residual: np.ndarray, huber_px: float) -> tuple[np.ndarray, float]:
    """Per-point IRLS weights (K,) and the weighted cost ``Σ w ‖r‖²`` [px²]."""
    norm_sq = np.einsum("ij,ij->i", residual, residual)
    norm = np.sqrt(norm_sq)
    weights = np.where(norm <= huber_px, 1.0, huber_px / np.maximum(norm, 1e-12))
    return weights, float(weights @ norm_sq)


def _normal_equations(
    jacobian: np.ndarray, weights: np.ndarray, residual: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Weighted normal matrix (dof, dof) and gradient (dof,) of the residuals."""
    dof = jacobian.shape[2]
    weighted = (jacobian * weights[:, None, None]).reshape(-1, dof)
    return weighted.T @ jacobian.reshape(-1, dof), weighted.T @ residual.reshape(-1)


def refine_pose(
    transform: np.ndarray,
    points_world: np.ndarray,
    uv: np.ndarray,
    stereo: RectifiedStereo,
    params: PoseParams,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Levenberg–Marquardt on the Huber-weighted reprojection error.

    Args:
        transform: (4, 4) initial ``world_M_camera``.
        points_world: (K, 3) world points [m].
        uv: (K, 2) observed left pixels [px].
        stereo: Camera intrinsics.
        params: Refinement parameters (mode, at most ``lm_iterations`` iterations, Huber
            threshold, residual floor of the covariance).

    Returns:
        The refined (4, 4) transform, the (6, 6) local-frame covariance and the RMS error [px].
    """
    up: np.ndarray | None = None
    basis: np.ndarray | None = None
    if params.mode == "3dof":
        up = np.asarray(params.up_axis_world, dtype=float)
        basis = plane_basis(up)
    count = len(points_world)
    damping = 1e-3
    points_camera, residual = _residual(transform, points_world, uv, stereo)
    weights, cost = _huber(residual, params.huber_px)
    jacobian = _jacobian(transform, points_camera, points_world, stereo, up, basis)
    normal, gradient = _normal_equations(jacobian, weights, residual)
    converged_sq = CONVERGED_STEP_PX**2 * max(count, 1)
    diagonal = np.diag_indices(normal.shape[0])
    for _ in range(params.lm_iterations):
        damped = normal.copy()
        damped[diagonal] += damping * (normal[diagonal] + 1e-9)
        solved, step = cv2.solve(damped, -gradient[:, None], flags=cv2.DECOMP_CHOLESKY)
        if not solved:  # not positive definite: rank-deficient geometry
            break
        step = step.ravel()
        small_step = float(step @ normal @ step) < converged_sq
        candidate = _apply(transform, step, up, basis)
        new_camera, new_residual = _residual(candidate, points_world, uv, stereo)
        new_weights, new_cost = _huber(new_residual, params.huber_px)
        if new_cost >= cost:
            if small_step:  # at the minimum up to noise: no smaller step would matter
                break
            damping *= 10.0
            continue
        small_step = small_step or cost - new_cost < 1e-6 * cost
        transform, residual, weights, cost = candidate, new_residual, new_weights, new_cost
        jacobian = _jacobian(transform, new_camera, points_world, stereo, up, basis)
        normal, gradient = _normal_equations(jacobian, weights, residual)
        damping *= 0.3
        if small_step:
            break
    dof = jacobian.shape[2]
    sigma_sq = max(cost / max(2 * count - dof, 1), params.min_sigma_px**2)
    inverted, inverse = cv2.invert(normal, flags=cv2.DECOMP_CHOLESKY)
    covariance_params = sigma_sq * inverse
    if not inverted or not np.all(np.isfinite(covariance_params)):
        covariance_params = np.eye(dof) * SINGULAR_VARIANCE
    if up is None:
        covariance = covariance_params
    else:
        rotation_t = transform[:3, :3].T
        mapping = np.zeros((6, 3))
        mapping[:3, :2] = rotation_t @ basis
        mapping[3:, 2] = rotation_t @ up
        projector = np.eye(6) - mapping @ np.linalg.pinv(mapping)
        covariance = mapping @ covariance_params @ mapping.T + params.fixed_dof_variance * projector
    covariance = 0.5 * (covariance + covariance.T)
    transform = transform.copy()  # products of exact rotations drift ~1e-16/step: re-project
    transform[:3, :3] = cv2.Rodrigues(cv2.Rodrigues(transform[:3, :3])[0])[0]
    rms = float(np.sqrt(np.mean(residual**2) * 2.0)) if count else 0.0
    return transform, covariance, rms
