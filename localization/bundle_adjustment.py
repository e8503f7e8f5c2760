"""Local bundle adjustment over a sliding window of keyframes (scipy ``least_squares``).

Unknowns are the poses of the window's free keyframes and the points they observe. Every
observation of those points contributes its stereo reprojection error in both rectified images,
``(u_left, v_left, u_right)`` [px]; observations by keyframes outside the free set (the window's
oldest keyframes, fixed for the gauge, and older ones) constrain the points with their poses held
fixed. Poses are perturbed on the right, ``world_M_camera · exp(v, ω)``, from their values at the
start of the call. The loss is the pseudo-Huber (``soft_l1``, ``2 (sqrt(1 + (r/s)²) - 1)``:
quadratic below ``s`` and linear above), per residual component: scipy's piecewise ``"huber"``
loss has a zero second derivative on the outliers, and with the LSMR trust-region solver it
stalled on a synthetic window (pose errors stayed at 6-10 cm where ``soft_l1`` reaches 2-4 mm).

The Jacobian is computed by finite differences under ``jac_sparsity``: each residual row depends
on one pose and one point, so scipy groups the columns into about nine evaluations of the
residual function per Jacobian, and the trust-region steps are solved with LSMR on the sparse
matrix. This needs nothing beyond scipy (already a dependency); gtsam/g2o/Ceres would be faster
for large problems with analytic Jacobians and Schur elimination, but windows of a few keyframes
and a few thousand points take a fraction of a second here, and gtsam adds a compiled dependency
with its own wheels and Python-version constraints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import csr_matrix

from localization.camera import RectifiedStereo
from localization.errors import ParameterError
from localization.map_builder import MapAccumulator


@dataclass(frozen=True)
class BundleParams:
    """Parameters of the local bundle adjustment.

    Attributes:
        window_keyframes: Keyframes in the sliding window (the newest ones) [-].
        fixed_keyframes: Oldest keyframes of the window held fixed (gauge) [-].
        huber_px: Scale of the pseudo-Huber loss: quadratic below, linear above [px].
        max_evaluations: Cap on residual evaluations of ``least_squares`` [-].
        relative_tolerance: Stop when an iteration lowers the cost by less than this fraction
            (``least_squares``' ``ftol``) [-].
        max_reprojection_px: Observations of the window whose stereo error stays larger are
            dropped after the adjustment [px].
    """

    window_keyframes: int = 5
    fixed_keyframes: int = 1
    huber_px: float = 1.0
    max_evaluations: int = 20
    relative_tolerance: float = 1e-4
    max_reprojection_px: float = 2.0

    def __post_init__(self) -> None:
        if not 1 <= self.fixed_keyframes < self.window_keyframes:
            raise ParameterError(
                "need 1 <= fixed_keyframes < window_keyframes, got "
                f"{self.fixed_keyframes}, {self.window_keyframes}"
            )
        if self.huber_px <= 0 or self.max_reprojection_px <= 0 or self.max_evaluations < 1:
            raise ParameterError("huber_px, max_reprojection_px > 0 and max_evaluations >= 1")
        if not 0 < self.relative_tolerance < 1:
            raise ParameterError(
                f"relative_tolerance must be in (0, 1), got {self.relative_tolerance}"
            )


@dataclass(frozen=True)
class BundleReport:
    """What one adjustment did.

    Attributes:
        free_keyframes: (F,) indices of the optimized keyframes.
        num_points: Optimized points [-].
        num_observations: Observations in the problem [-].
        initial_rms_px: RMS residual before [px].
        final_rms_px: RMS residual after [px].
        dropped_observations: Observations removed as outliers afterwards [-].
    """

    free_keyframes: np.ndarray
    num_points: int
    num_observations: int
    initial_rms_px: float
    final_rms_px: float
    dropped_observations: int


def _rotations(rotation_vectors: np.ndarray) -> np.ndarray:
    """Batched Rodrigues formula: (F, 3) rotation vectors [rad] to (F, 3, 3) rotations."""
    angle = np.linalg.norm(rotation_vectors, axis=1)
    small = angle < 1e-12
    safe = np.where(small, 1.0, angle)
    axis = rotation_vectors / safe[:, None]
    x, y, z = axis[:, 0], axis[:, 1], axis[:, 2]
    zero = np.zeros_like(x)
    k = np.stack([zero, -z, y, z, zero, -x, -y, x, zero], axis=1).reshape(-1, 3, 3)
    sin = np.where(small, 0.0, np.sin(angle))[:, None, None]
    cos_term = np.where(small, 0.0, 1.0 - np.cos(angle))[:, None, None]
    return np.eye(3) + sin * k + cos_term * (k @ k)


def stereo_projection(stereo: RectifiedStereo, points_camera: np.ndarray) -> np.ndarray:
    """(O, 3) left-camera points [m] to (O, 3) pixels (u_left, v_left, u_right) [px]."""
    inv_z = 1.0 / np.maximum(points_camera[:, 2], 1e-6)
    u_left = stereo.fx * points_camera[:, 0] * inv_z + stereo.cx
    v_left = stereo.fy * points_camera[:, 1] * inv_z + stereo.cy
    u_right = u_left - stereo.fx * stereo.baseline_m * inv_z
    return np.stack([u_left, v_left, u_right], axis=1)


def _sparsity(
    obs_free: np.ndarray, obs_point: np.ndarray, num_free: int, num_points: int
) -> csr_matrix:
    """(3O, 6F + 3P) pattern: a row depends on its keyframe's pose (if free) and its point."""
    count = len(obs_point)
    rows_obs = np.repeat(np.arange(3 * count).reshape(count, 3), 3, axis=1)  # (O, 9)
    point_cols = 6 * num_free + 3 * obs_point[:, None] + np.arange(3)
    rows, cols = [rows_obs.ravel()], [np.tile(point_cols, (1, 3)).ravel()]
    free = obs_free >= 0
    pose_rows = np.repeat(np.arange(3 * count).reshape(count, 3)[free], 6, axis=1)
    pose_cols = np.tile(6 * obs_free[free, None] + np.arange(6), (1, 3))
    rows.append(pose_rows.ravel())
    cols.append(pose_cols.ravel())
    rows_all, cols_all = np.concatenate(rows), np.concatenate(cols)
    return csr_matrix(
        (np.ones(len(rows_all), dtype=np.int8), (rows_all, cols_all)),
        shape=(3 * count, 6 * num_free + 3 * num_points),
    )


def local_bundle_adjustment(accumulator: MapAccumulator, params: BundleParams) -> BundleReport:
    """Adjust the newest keyframes' poses and their points in place on ``accumulator``.

    Args:
        accumulator: The growing map (its last keyframe is the newest).
        params: Window and loss parameters.

    Returns:
        A report; nothing is optimized while the map has no more than ``fixed_keyframes``
        keyframes or no point.
    """
    num_keyframes = len(accumulator.poses)
    first_free = max(num_keyframes - params.window_keyframes, 0) + params.fixed_keyframes
    free_keyframes = np.arange(first_free, num_keyframes)
    keyframe, point, uv, disparity, _ = accumulator.observation_arrays()
    empty = BundleReport(free_keyframes[:0], 0, 0, 0.0, 0.0, 0)
    if free_keyframes.size == 0 or point.size == 0:
        return empty
    points_used = np.unique(point[keyframe >= first_free])
    if points_used.size == 0:
        return empty
    point_local = np.full(accumulator.num_points, -1, dtype=np.int64)
    point_local[points_used] = np.arange(points_used.size)
    in_problem = np.flatnonzero(point_local[point] >= 0)
    obs_keyframe, obs_point = keyframe[in_problem], point_local[point[in_problem]]
    observed = np.stack(
        [uv[in_problem, 0], uv[in_problem, 1], uv[in_problem, 0] - disparity[in_problem]], axis=1
    )
    obs_free = np.where(obs_keyframe >= first_free, obs_keyframe - first_free, -1)
    poses = np.stack(accumulator.poses)
    start_poses = poses[free_keyframes]
    num_free, num_points = len(free_keyframes), len(points_used)
    stereo = accumulator.stereo

    def unpack(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        steps = x[: 6 * num_free].reshape(num_free, 6)
        rotation_free = start_poses[:, :3, :3] @ _rotations(steps[:, 3:])
        translation_free = start_poses[:, :3, 3] + np.einsum(
            "fij,fj->fi", start_poses[:, :3, :3], steps[:, :3]
        )
        return rotation_free, translation_free, x[6 * num_free :].reshape(num_points, 3)

    fixed_rotation = poses[obs_keyframe, :3, :3]
    fixed_translation = poses[obs_keyframe, :3, 3]
    free_rows = np.flatnonzero(obs_free >= 0)

    def residuals(x: np.ndarray) -> np.ndarray:
        rotation_free, translation_free, points = unpack(x)
        rotation, translation = fixed_rotation.copy(), fixed_translation.copy()
        rotation[free_rows] = rotation_free[obs_free[free_rows]]
        translation[free_rows] = translation_free[obs_free[free_rows]]
        camera = np.einsum("oji,oj->oi", rotation, points[obs_point] - translation)
        return (stereo_projection(stereo, camera) - observed).ravel()

    x0 = np.concatenate([np.zeros(6 * num_free), accumulator.point_array()[points_used].ravel()])
    initial = residuals(x0)
    solution = least_squares(
        residuals,
        x0,
        jac_sparsity=_sparsity(obs_free, obs_point, num_free, num_points),
        method="trf",
        loss="soft_l1",
        f_scale=params.huber_px,
        x_scale="jac",
        max_nfev=params.max_evaluations,
        ftol=params.relative_tolerance,
        xtol=1e-8,
    )
    rotation_free, translation_free, points = unpack(solution.x)
    new_poses = np.tile(np.eye(4), (num_free, 1, 1))
    new_poses[:, :3, :3], new_poses[:, :3, 3] = rotation_free, translation_free
    accumulator.set_estimates(free_keyframes, new_poses, points_used, points)
    error = np.linalg.norm(solution.fun.reshape(-1, 3), axis=1)
    keep = np.ones(len(point), dtype=bool)
    keep[in_problem] = error <= params.max_reprojection_px
    dropped = int((~keep).sum())
    if dropped:
        accumulator.drop_observations(keep)
    return BundleReport(
        free_keyframes,
        num_points,
        len(in_problem),
        float(np.sqrt(np.mean(initial**2))),
        float(np.sqrt(np.mean(solution.fun**2))),
        dropped,
    )
