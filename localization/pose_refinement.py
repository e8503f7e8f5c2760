"""Levenberg–Marquardt refinement of a camera pose on the Huber-weighted reprojection error.

Minimizes ``Σ ρ(‖z_i − K (R x_i + t)‖)`` (the paper's Eq. 8 with a Huber loss ρ) by iteratively
reweighted Levenberg–Marquardt with an analytic Jacobian. 6-DoF updates are right perturbations
``world_M_camera · exp(ξ)`` with ξ = (v, ω) in the camera frame; 3-DoF updates move x, y in the
plane orthogonal to the up axis and rotate about it (z, roll and pitch stay fixed); their normal
equations are the 6-DoF ones projected on those three directions. The loop stops as soon as a
step (accepted or not) moves the reprojections by less than ``CONVERGED_STEP_PX`` (RMS).
Everything is vectorized over the points, in a (2, K) residual layout. The covariance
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
    b1 /= np.sqrt(b1 @ b1)
    x, y, z = up
    b2 = (y * b1[2] - z * b1[1], z * b1[0] - x * b1[2], x * b1[1] - y * b1[0])  # up × b1
    return np.array([[b1[0], b2[0]], [b1[1], b2[1]], [b1[2], b2[2]]])


def _evaluate(
    transform: np.ndarray,
    points_world: np.ndarray,
    focal: np.ndarray,
    offset: np.ndarray,
    huber_px: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Residuals of ``world_M_camera`` with their Huber IRLS weights.

    Args:
        transform: (4, 4) ``world_M_camera``.
        points_world: (3, K) world points, transposed [m].
        focal: (2, 1) (fx, fy) [px].
        offset: (2, K) principal point minus the observed pixels [px].
        huber_px: Huber threshold [px].

    Returns:
        Camera points (3, K) [m] with the inverse depth in place of z [1/m], residuals (2, K)
        (u then v) [px], weights (K,) and the weighted cost ``Σ w ‖r‖²`` [px²].
    """
    rotation_t = transform[:3, :3].T
    points = rotation_t @ points_world  # (3, K)
    points -= (rotation_t @ transform[:3, 3])[:, None]
    inv_z = points[2]
    np.maximum(inv_z, 1e-6, out=inv_z)
    np.reciprocal(inv_z, out=inv_z)
    residual = points[:2] * inv_z
    residual *= focal
    residual += offset
    norm_sq = residual[0] * residual[0]
    norm_sq += residual[1] * residual[1]
    weights = np.minimum(huber_px / np.sqrt(np.maximum(norm_sq, 1e-24)), 1.0)
    return points, residual, weights, float(weights @ norm_sq)


def _normal_equations(
    points: np.ndarray,
    residual: np.ndarray,
    weights: np.ndarray,
    focal: np.ndarray,
    mapping: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Weighted normal matrix (dof, dof) and gradient (dof,) of the residuals.

    The analytic Jacobian of the right perturbation ``world_M_camera · exp(ξ)``, ξ = (v, ω),
    is built as (6, 2, K) rows (one per parameter; u residuals, then v); a 3-DoF update is the
    right perturbation ``mapping @ step``, so its normal equations are the 6-DoF ones projected
    by the (6, 3) ``mapping``. ``points`` is the (3, K) output of :func:`_evaluate`.
    """
    count = residual.shape[1]
    inv_z = points[2]
    xz = points[0] * inv_z
    yz = points[1] * inv_z
    jacobian = np.empty((6, 2, count))
    np.negative(inv_z, out=jacobian[0, 0])
    jacobian[0, 1] = 0.0
    jacobian[1, 0] = 0.0
    jacobian[1, 1] = jacobian[0, 0]
    np.multiply(xz, inv_z, out=jacobian[2, 0])
    np.multiply(yz, inv_z, out=jacobian[2, 1])
    np.multiply(xz, yz, out=jacobian[3, 0])
    np.multiply(yz, yz, out=jacobian[3, 1])
    jacobian[3, 1] += 1.0
    np.multiply(xz, xz, out=jacobian[4, 0])
    jacobian[4, 0] += 1.0
    np.negative(jacobian[4, 0], out=jacobian[4, 0])
    np.negative(jacobian[3, 0], out=jacobian[4, 1])
    jacobian[5, 0] = yz
    np.negative(xz, out=jacobian[5, 1])
    jacobian *= focal
    flat = jacobian.reshape(6, 2 * count)
    weighted = (jacobian * weights).reshape(6, 2 * count)
    normal = weighted @ flat.T
    gradient = weighted @ residual.reshape(-1)
    if mapping is None:
        return normal, gradient
    return mapping.T @ normal @ mapping, mapping.T @ gradient


def _planar_mapping(transform: np.ndarray, up: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """(6, 3) right perturbation (v, ω) of a 3-DoF step (planar translation, yaw about up).

    ``t + basis · s`` is ``t + R v`` with ``v = Rᵀ basis s``, and ``exp(θ up) R`` is
    ``R exp(θ Rᵀ up)``; the columns are orthonormal.
    """
    rotation_t = transform[:3, :3].T
    mapping = np.zeros((6, 3))
    mapping[:3, :2] = rotation_t @ basis
    mapping[3:, 2] = rotation_t @ up
    return mapping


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
    mapping: np.ndarray | None = None
    if params.mode == "3dof":
        up = np.asarray(params.up_axis_world, dtype=float)
        basis = plane_basis(up)
        mapping = _planar_mapping(transform, up, basis)
    count = len(points_world)
    points_world = np.ascontiguousarray(np.asarray(points_world, dtype=float).T)  # (3, K)
    focal = np.array([[stereo.fx], [stereo.fy]])
    offset = np.array([[stereo.cx], [stereo.cy]]) - uv.T
    huber = params.huber_px
    damping = 1e-3
    points, residual, weights, cost = _evaluate(transform, points_world, focal, offset, huber)
    normal, gradient = _normal_equations(points, residual, weights, focal, mapping)
    converged_sq = CONVERGED_STEP_PX**2 * max(count, 1)
    dof = normal.shape[0]
    diagonal = np.diag_indices(dof)
    for _ in range(params.lm_iterations):
        damped = normal.copy()
        damped[diagonal] += damping * (normal[diagonal] + 1e-9)
        solved, step = cv2.solve(damped, -gradient[:, None], flags=cv2.DECOMP_CHOLESKY)
        if not solved:  # not positive definite: rank-deficient geometry
            break
        step = step.ravel()
        small_step = float(step @ normal @ step) < converged_sq
        candidate = _apply(transform, step, up, basis)
        new = _evaluate(candidate, points_world, focal, offset, huber)
        new_cost = new[3]
        if new_cost >= cost:
            if small_step:  # at the minimum up to noise: no smaller step would matter
                break
            damping *= 10.0
            continue
        small_step = small_step or cost - new_cost < 1e-6 * cost
        transform = candidate
        points, residual, weights, cost = new
        if up is not None:
            mapping = _planar_mapping(transform, up, basis)
        normal, gradient = _normal_equations(points, residual, weights, focal, mapping)
        damping *= 0.3
        if small_step:
            break
    sigma_sq = max(cost / max(2 * count - dof, 1), params.min_sigma_px**2)
    inverted, inverse = cv2.invert(normal, flags=cv2.DECOMP_CHOLESKY)
    covariance_params = sigma_sq * inverse
    if not inverted or not np.all(np.isfinite(covariance_params)):
        covariance_params = np.eye(dof) * SINGULAR_VARIANCE
    if mapping is None:
        covariance = covariance_params
    else:  # orthonormal columns: the fixed directions are the complement of their span
        projector = np.eye(6) - mapping @ mapping.T
        covariance = mapping @ covariance_params @ mapping.T + params.fixed_dof_variance * projector
    covariance = 0.5 * (covariance + covariance.T)
    transform = transform.copy()  # products of exact rotations drift ~1e-16/step: re-project
    transform[:3, :3] = cv2.Rodrigues(cv2.Rodrigues(transform[:3, :3])[0])[0]
    rms = float(np.sqrt(np.mean(residual**2) * 2.0)) if count else 0.0
    return transform, covariance, rms
