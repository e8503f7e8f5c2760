"""Camera pose from 2D–3D correspondences: RANSAC, then Levenberg–Marquardt on reprojection error.

The unknown is ``world_M_camera``. Hypotheses come from minimal sets of stereo points: three
3D–3D pairs aligned by a batched Kabsch (6-DoF mode) or two pairs in the ground plane (3-DoF mode:
x, y and yaw about the world up axis, with z, roll and pitch taken from the prior pose). Every
hypothesis is scored at once on all correspondences by the truncated left-image reprojection error
(MSAC). Levenberg–Marquardt then minimizes the Huber-weighted reprojection error
``Σ ‖z_i − K (R x_i + t)‖²`` of the inliers (the paper's Eq. 8), inliers are re-selected with the
refined pose and the refinement repeated.

6-DoF updates are right perturbations ``world_M_camera · exp(ξ)`` with ξ = (v, ω) in the camera
frame, so the covariance ``σ² (JᵀWJ)⁻¹`` is the local-frame covariance ordered
(x, y, z, rx, ry, rz).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from localization.camera import RectifiedStereo
from localization.errors import ParameterError
from localization.se3 import kabsch_batch, rotation_about_axis, rotation_from_vector, skew

POSE_MODES = ("6dof", "3dof")


@dataclass(frozen=True)
class PoseParams:
    """Parameters of robust pose estimation.

    Attributes:
        mode: ``"6dof"`` or ``"3dof"`` (x, y, yaw about ``up_axis_world``; z, roll, pitch fixed).
        up_axis_world: (3,) world up direction used by the 3-DoF mode [-].
        ransac_hypotheses: Number of minimal-set hypotheses drawn [-].
        score_subset: Hypotheses are ranked on at most this many random correspondences [-].
        inlier_threshold_px: Largest reprojection error of an inlier [px].
        min_inliers: Fewest inliers of an accepted pose [-].
        min_inlier_ratio: Smallest accepted inlier fraction of the correspondences [-].
        lm_iterations: Levenberg–Marquardt iterations per refinement [-].
        huber_px: Huber loss threshold of the refinement [px].
        min_sigma_px: Floor of the residual standard deviation used in the covariance [px].
        fixed_dof_variance: Variance given to the fixed directions of the 3-DoF mode [m², rad²].
        seed: Seed of the sampler (each call draws the same samples for the same input) [-].
    """

    mode: str = "6dof"
    up_axis_world: tuple[float, float, float] = (0.0, 0.0, 1.0)
    ransac_hypotheses: int = 64
    score_subset: int = 160
    inlier_threshold_px: float = 2.0
    min_inliers: int = 12
    min_inlier_ratio: float = 0.2
    lm_iterations: int = 8
    huber_px: float = 1.0
    min_sigma_px: float = 0.3
    fixed_dof_variance: float = 1e-8
    seed: int = 0

    def __post_init__(self) -> None:
        if self.mode not in POSE_MODES:
            raise ParameterError(f"unknown pose mode {self.mode!r}; valid: {POSE_MODES}")
        up = np.asarray(self.up_axis_world, dtype=float)
        if up.shape != (3,) or not np.isclose(np.linalg.norm(up), 1.0, atol=1e-6):
            raise ParameterError(f"up_axis_world must be a unit (3,) vector, got {up}")
        if self.score_subset < 8:
            raise ParameterError(f"score_subset must be >= 8, got {self.score_subset}")
        if self.ransac_hypotheses < 1 or self.min_inliers < 3 or self.lm_iterations < 1:
            raise ParameterError(
                "need ransac_hypotheses >= 1, min_inliers >= 3, lm_iterations >= 1"
            )
        if self.inlier_threshold_px <= 0 or self.huber_px <= 0 or self.min_sigma_px <= 0:
            raise ParameterError("inlier_threshold_px, huber_px and min_sigma_px must be > 0")
        if not 0.0 <= self.min_inlier_ratio <= 1.0:
            raise ParameterError(f"min_inlier_ratio must be in [0, 1], got {self.min_inlier_ratio}")


@dataclass(frozen=True)
class PoseResult:
    """Outcome of robust pose estimation.

    Attributes:
        success: Whether a pose passing the inlier tests was found.
        transform_camera_to_world: (4, 4) ``world_M_camera`` (the prior when unsuccessful).
        covariance: (6, 6) local-frame covariance (x, y, z, rx, ry, rz) [m², rad²].
        inliers: (M,) inlier mask over the correspondences.
        rms_px: RMS reprojection error of the inliers [px].
        reason: Empty on success, else why the pose was refused.
    """

    success: bool
    transform_camera_to_world: np.ndarray
    covariance: np.ndarray
    inliers: np.ndarray
    rms_px: float
    reason: str = ""


def _reproject(
    rotation: np.ndarray, translation: np.ndarray, points_world: np.ndarray, stereo: RectifiedStereo
) -> tuple[np.ndarray, np.ndarray]:
    """Camera points (..., M, 3) and pixels (..., M, 2) of world points under world_M_camera."""
    if rotation.ndim == 2:
        points_camera = (points_world - translation) @ rotation
    else:
        points_camera = (points_world[None] - translation[:, None, :]) @ rotation
    z = points_camera[..., 2]
    safe_z = np.where(z > 1e-6, z, 1e-6)
    pixels = np.stack(
        [
            stereo.fx * points_camera[..., 0] / safe_z + stereo.cx,
            stereo.fy * points_camera[..., 1] / safe_z + stereo.cy,
        ],
        axis=-1,
    )
    return points_camera, pixels


def _plane_basis(up: np.ndarray) -> np.ndarray:
    """(3, 2) orthonormal basis (b1, b2) of the plane orthogonal to ``up`` with b1 × b2 = up."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    b1 = helper - up * (helper @ up)
    b1 /= np.linalg.norm(b1)
    b2 = np.cross(up, b1)
    return np.stack([b1, b2], axis=1)


def _draw_samples(population: int, size: int, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count', size) index sets without repeated indices within a set (count' <= count)."""
    samples = rng.integers(0, population, size=(count, size))
    sorted_samples = np.sort(samples, axis=1)
    distinct = np.all(sorted_samples[:, 1:] != sorted_samples[:, :-1], axis=1)
    return samples[distinct]


def _hypotheses_6dof(
    points_camera: np.ndarray, points_world: np.ndarray, count: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    samples = _draw_samples(len(points_world), 3, count, rng)
    source, target = points_camera[samples], points_world[samples]
    area = np.linalg.norm(
        np.cross(source[:, 1] - source[:, 0], source[:, 2] - source[:, 0]), axis=1
    )
    keep = area > 1e-4
    return kabsch_batch(source[keep], target[keep])


def _hypotheses_3dof(
    points_camera: np.ndarray,
    points_world: np.ndarray,
    prior: np.ndarray,
    up: np.ndarray,
    count: int,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    basis = _plane_basis(up)
    tilted = points_camera @ prior[:3, :3].T  # world-oriented up to a yaw about up
    samples = _draw_samples(len(points_world), 2, count, rng)
    a = tilted[samples] @ basis  # (H, 2, 2) plane coordinates
    b = points_world[samples] @ basis
    a_centred = a - a.mean(axis=1, keepdims=True)
    b_centred = b - b.mean(axis=1, keepdims=True)
    dot = np.sum(a_centred * b_centred, axis=(1, 2))
    cross = np.sum(
        a_centred[..., 0] * b_centred[..., 1] - a_centred[..., 1] * b_centred[..., 0], axis=1
    )
    yaw = np.arctan2(cross, dot)
    cos, sin = np.cos(yaw), np.sin(yaw)
    rot2 = np.stack([np.stack([cos, -sin], -1), np.stack([sin, cos], -1)], -2)
    t2 = b.mean(axis=1) - np.einsum("hij,hj->hi", rot2, a.mean(axis=1))
    up_skew = skew(up)
    outer = np.outer(up, up)
    rot_up = (
        np.eye(3)[None] * cos[:, None, None]
        + sin[:, None, None] * up_skew[None]
        + (1.0 - cos[:, None, None]) * outer[None]
    )
    rotation = rot_up @ prior[:3, :3]
    translation = t2 @ basis.T + up * (prior[:3, 3] @ up)
    return rotation, translation


def _score(
    rotation: np.ndarray,
    translation: np.ndarray,
    points_world: np.ndarray,
    uv: np.ndarray,
    stereo: RectifiedStereo,
    threshold_px: float,
) -> tuple[int, np.ndarray]:
    """Index of the best hypothesis (MSAC) and its inlier mask."""
    points_camera, pixels = _reproject(rotation, translation, points_world, stereo)
    error_sq = np.sum((pixels - uv[None]) ** 2, axis=-1)
    error_sq = np.where(points_camera[..., 2] > 1e-3, error_sq, np.inf)
    threshold_sq = threshold_px**2
    cost = np.minimum(error_sq, threshold_sq).sum(axis=1)
    best = int(np.argmin(cost))
    return best, error_sq[best] < threshold_sq


def _residuals_and_jacobian(
    transform: np.ndarray,
    points_world: np.ndarray,
    uv: np.ndarray,
    stereo: RectifiedStereo,
    mode: str,
    up: np.ndarray,
    basis: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Residuals (2K,) [px] and Jacobian (2K, dof) of the pose update."""
    rotation, translation = transform[:3, :3], transform[:3, 3]
    points_camera, pixels = _reproject(rotation, translation, points_world, stereo)
    residual = (pixels - uv).reshape(-1)
    x, y = points_camera[:, 0], points_camera[:, 1]
    inv_z = 1.0 / np.maximum(points_camera[:, 2], 1e-6)
    fx, fy = stereo.fx, stereo.fy
    if mode == "6dof":
        jacobian = np.empty((len(x), 2, 6))
        xz, yz = x * inv_z, y * inv_z
        jacobian[:, 0, 0] = -fx * inv_z
        jacobian[:, 0, 1] = 0.0
        jacobian[:, 0, 2] = fx * xz * inv_z
        jacobian[:, 0, 3] = fx * xz * yz
        jacobian[:, 0, 4] = -fx * (1.0 + xz * xz)
        jacobian[:, 0, 5] = fx * yz
        jacobian[:, 1, 0] = 0.0
        jacobian[:, 1, 1] = -fy * inv_z
        jacobian[:, 1, 2] = fy * yz * inv_z
        jacobian[:, 1, 3] = fy * (1.0 + yz * yz)
        jacobian[:, 1, 4] = -fy * xz * yz
        jacobian[:, 1, 5] = -fy * xz
        return residual, jacobian.reshape(len(x) * 2, 6)
    d_pixel = np.zeros((len(x), 2, 3))
    d_pixel[:, 0, 0] = fx * inv_z
    d_pixel[:, 0, 2] = -fx * x * inv_z**2
    d_pixel[:, 1, 1] = fy * inv_z
    d_pixel[:, 1, 2] = -fy * y * inv_z**2
    d_point = np.empty((len(x), 3, 3))
    d_point[:, :, :2] = -rotation.T @ basis
    d_point[:, :, 2] = -(np.cross(up, points_world - translation) @ rotation)
    jacobian = np.matmul(d_pixel, d_point).reshape(len(x) * 2, 3)
    return residual, jacobian


def _apply(
    transform: np.ndarray, step: np.ndarray, mode: str, up: np.ndarray, basis: np.ndarray
) -> np.ndarray:
    updated = transform.copy()
    if mode == "6dof":
        updated[:3, :3] = transform[:3, :3] @ rotation_from_vector(step[3:])
        updated[:3, 3] = transform[:3, 3] + transform[:3, :3] @ step[:3]
    else:
        updated[:3, :3] = rotation_about_axis(up, step[2]) @ transform[:3, :3]
        updated[:3, 3] = transform[:3, 3] + basis @ step[:2]
    return updated


def _huber_weights(residual: np.ndarray, huber_px: float) -> np.ndarray:
    norm = np.repeat(np.linalg.norm(residual.reshape(-1, 2), axis=1), 2)
    return np.where(norm <= huber_px, 1.0, huber_px / np.maximum(norm, 1e-12))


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
        params: Refinement parameters (mode, iterations, Huber threshold).

    Returns:
        The refined (4, 4) transform, the (6, 6) local-frame covariance and the RMS error [px].
    """
    up = np.asarray(params.up_axis_world, dtype=float)
    basis = _plane_basis(up)
    damping = 1e-3
    residual, jacobian = _residuals_and_jacobian(
        transform, points_world, uv, stereo, params.mode, up, basis
    )
    weights = _huber_weights(residual, params.huber_px)
    cost = float(np.sum(weights * residual**2))
    for _ in range(params.lm_iterations):
        normal = jacobian.T @ (weights[:, None] * jacobian)
        gradient = jacobian.T @ (weights * residual)
        try:
            step = -np.linalg.solve(normal + damping * np.diag(np.diag(normal) + 1e-9), gradient)
        except np.linalg.LinAlgError:
            break
        candidate = _apply(transform, step, params.mode, up, basis)
        new_residual, new_jacobian = _residuals_and_jacobian(
            candidate, points_world, uv, stereo, params.mode, up, basis
        )
        new_weights = _huber_weights(new_residual, params.huber_px)
        new_cost = float(np.sum(new_weights * new_residual**2))
        if new_cost < cost:
            transform, residual, jacobian, weights = (
                candidate,
                new_residual,
                new_jacobian,
                new_weights,
            )
            converged = cost - new_cost < 1e-6 * max(cost, 1e-12)
            cost, damping = new_cost, damping * 0.3
            if converged or np.linalg.norm(step) < 1e-10:
                break
        else:
            damping *= 10.0
    dof = jacobian.shape[1]
    normal = jacobian.T @ (weights[:, None] * jacobian)
    sigma_sq = max(cost / max(len(residual) - dof, 1), params.min_sigma_px**2)
    try:
        covariance_params = sigma_sq * np.linalg.inv(normal)
    except np.linalg.LinAlgError:
        covariance_params = np.eye(dof) * 1e6
    if not np.all(np.isfinite(covariance_params)):
        covariance_params = np.eye(dof) * 1e6
    if params.mode == "6dof":
        covariance = covariance_params
    else:
        rotation_t = transform[:3, :3].T
        mapping = np.zeros((6, 3))
        mapping[:3, :2] = rotation_t @ basis
        mapping[3:, 2] = rotation_t @ up
        projector = np.eye(6) - mapping @ np.linalg.pinv(mapping)
        covariance = mapping @ covariance_params @ mapping.T + params.fixed_dof_variance * projector
    covariance = 0.5 * (covariance + covariance.T)
    u, _, vt = np.linalg.svd(transform[:3, :3])  # products of exact rotations drift ~1e-16/step
    transform = transform.copy()
    transform[:3, :3] = u @ vt
    rms = float(np.sqrt(np.mean(residual.reshape(-1, 2) ** 2) * 2.0)) if len(residual) else 0.0
    return transform, covariance, rms


def estimate_pose(
    points_world: np.ndarray,
    uv: np.ndarray,
    points_camera: np.ndarray,
    has_depth: np.ndarray,
    stereo: RectifiedStereo,
    params: PoseParams,
    prior_pose: np.ndarray | None = None,
) -> PoseResult:
    """Robust camera pose from putative 2D–3D matches.

    Args:
        points_world: (M, 3) matched map points [m].
        uv: (M, 2) matched left-image features [px].
        points_camera: (M, 3) stereo points of the features in the camera frame [m].
        has_depth: (M,) which features have a stereo point (hypotheses use only these).
        stereo: Camera intrinsics.
        params: Estimation parameters.
        prior_pose: (4, 4) predicted ``world_M_camera``; required in 3-DoF mode (it gives z, roll
            and pitch), also tried as a hypothesis in 6-DoF mode.

    Returns:
        The pose result; ``success`` is False (with a reason) when the inlier tests fail.
    """
    count = len(points_world)
    fallback = np.eye(4) if prior_pose is None else np.asarray(prior_pose, dtype=float)
    refused = PoseResult(False, fallback, np.eye(6) * 1e6, np.zeros(count, dtype=bool), np.inf)
    if params.mode == "3dof" and prior_pose is None:
        raise ParameterError("3-DoF pose estimation needs prior_pose (it fixes z, roll and pitch)")
    minimal = 3 if params.mode == "6dof" else 2
    depth_index = np.flatnonzero(has_depth)
    if count < params.min_inliers or depth_index.size < minimal:
        return PoseResult(
            False,
            fallback,
            refused.covariance,
            refused.inliers,
            np.inf,
            f"{count} matches ({depth_index.size} with depth), need >= {params.min_inliers}",
        )
    rng = np.random.default_rng(params.seed)
    up = np.asarray(params.up_axis_world, dtype=float)
    cam, world = points_camera[depth_index], points_world[depth_index]
    if params.mode == "6dof":
        rotation, translation = _hypotheses_6dof(cam, world, params.ransac_hypotheses, rng)
        if prior_pose is not None:
            rotation = np.concatenate([rotation, fallback[None, :3, :3]])
            translation = np.concatenate([translation, fallback[None, :3, 3]])
    else:
        rotation, translation = _hypotheses_3dof(
            cam, world, fallback, up, params.ransac_hypotheses, rng
        )
    if len(rotation) == 0:
        return PoseResult(
            False, fallback, refused.covariance, refused.inliers, np.inf, "degenerate samples"
        )
    best, inliers = _score(
        rotation, translation, points_world, uv, stereo, params.inlier_threshold_px
    )
    transform = np.eye(4)
    transform[:3, :3], transform[:3, 3] = rotation[best], translation[best]
    covariance, rms = refused.covariance, np.inf
    for _ in range(2):
        if inliers.sum() < params.min_inliers:
            break
        transform, covariance, rms = refine_pose(
            transform, points_world[inliers], uv[inliers], stereo, params
        )
        points_cam, pixels = _reproject(transform[:3, :3], transform[:3, 3], points_world, stereo)
        error_sq = np.sum((pixels - uv) ** 2, axis=1)
        inliers = (error_sq < params.inlier_threshold_px**2) & (points_cam[:, 2] > 1e-3)
    n_inliers = int(inliers.sum())
    if n_inliers < params.min_inliers or n_inliers < params.min_inlier_ratio * count:
        return PoseResult(
            False,
            fallback,
            refused.covariance,
            inliers,
            rms,
            f"{n_inliers} inliers of {count} matches (need >= {params.min_inliers} and "
            f">= {params.min_inlier_ratio:.0%})",
        )
    if not (np.all(np.isfinite(transform)) and np.all(np.isfinite(covariance))):
        return PoseResult(
            False, fallback, refused.covariance, inliers, rms, "non-finite refinement"
        )
    return PoseResult(True, transform, covariance, inliers, rms)
