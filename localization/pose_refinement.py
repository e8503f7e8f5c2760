"""Levenberg–Marquardt refinement of a camera pose on the Huber-weighted reprojection error.

Minimizes ``Σ ρ(‖z_i − K (R x_i + t)‖)`` (the paper's Eq. 8 with a Huber loss ρ) by iteratively
reweighted Levenberg–Marquardt with an analytic Jacobian. 6-DoF updates are right perturbations
``world_M_camera · exp(ξ)`` with ξ = (v, ω) in the camera frame; 3-DoF updates move x, y in the
plane orthogonal to the up axis and rotate about it (z, roll and pitch stay fixed); their normal
equations are the 6-DoF ones projected on those three directions. The loop stops as soon as a
step (accepted or not) moves the reprojections by less than ``CONVERGED_STEP_PX`` (RMS), or an
accepted one lowers the cost by less than ``CONVERGED_COST_RATIO`` of it.
:func:`refine_pose_on_inliers` (the localizer's fast path) stops earlier, before trying a step
that the linearized model predicts to lower the cost by less than ``PREDICTIVE_COST_RATIO`` of
it: far below the pixel noise, it spares the confirming evaluations and the damped retries at
the optimum (tracking against the map and SLAM keep the plain test: SLAM on KITTI loses track
with the predictive one, measured).
Everything is vectorized over the points, in a (2, K) residual layout. The covariance
``σ² (JᵀWJ)⁻¹`` is in the local frame, ordered (x, y, z, rx, ry, rz).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import cv2
import numpy as np

from localization.camera import RectifiedStereo

if TYPE_CHECKING:
    from localization.pose import PoseParams

CONVERGED_STEP_PX = 1e-3  # [px] RMS reprojection change of a step below which LM stops
CONVERGED_COST_RATIO = 1e-6  # [-] relative cost decrease of an accepted step that stops LM
PREDICTIVE_COST_RATIO = 1e-5  # [-] the same, achieved or predicted, in the predictive mode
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


@dataclass
class _Problem:
    """One refinement's data and state: the points, the current pose and its linearization."""

    points_world: np.ndarray  # (3, K) [m]
    offset: np.ndarray  # (2, K) principal point minus the observed pixels [px]
    focal: np.ndarray  # (2, 1) [px]
    huber_px: float
    up: np.ndarray | None  # 3-DoF: the up axis and the planar basis, else None
    basis: np.ndarray | None
    transform: np.ndarray  # (4, 4) world_M_camera
    points: np.ndarray = field(init=False)  # (3, K) camera points, inverse depth as z
    residual: np.ndarray = field(init=False)  # (2, K) [px]
    weights: np.ndarray = field(init=False)  # (K,) Huber weights
    cost: float = field(init=False)  # Σ w ‖r‖² [px²]
    normal: np.ndarray = field(init=False)  # (dof, dof)
    gradient: np.ndarray = field(init=False)  # (dof,)
    mapping: np.ndarray | None = field(init=False)  # (6, 3) 3-DoF perturbation, else None

    def __post_init__(self) -> None:
        evaluation = _evaluate(
            self.transform, self.points_world, self.focal, self.offset, self.huber_px
        )
        self.points, self.residual, self.weights, self.cost = evaluation
        self.linearize()

    def linearize(self) -> None:
        """Normal equations at the current pose."""
        self.mapping = None
        if self.up is not None:
            self.mapping = _planar_mapping(self.transform, self.up, self.basis)
        self.normal, self.gradient = _normal_equations(
            self.points, self.residual, self.weights, self.focal, self.mapping
        )

    def subset(self, keep: np.ndarray) -> _Problem:
        """The same problem restricted to the points of a (K,) mask, at the current pose."""
        restricted = object.__new__(_Problem)
        restricted.points_world = self.points_world[:, keep]
        restricted.offset = self.offset[:, keep]
        restricted.focal, restricted.huber_px = self.focal, self.huber_px
        restricted.up, restricted.basis = self.up, self.basis
        restricted.transform = self.transform
        restricted.points = self.points[:, keep]
        restricted.residual = self.residual[:, keep]
        restricted.weights = self.weights[keep]
        restricted.cost = float(
            restricted.weights @ np.einsum("ik,ik->k", restricted.residual, restricted.residual)
        )
        restricted.linearize()
        return restricted


def _problem(
    transform: np.ndarray,
    points_world: np.ndarray,
    uv: np.ndarray,
    stereo: RectifiedStereo,
    params: PoseParams,
) -> _Problem:
    up = basis = None
    if params.mode == "3dof":
        up = np.asarray(params.up_axis_world, dtype=float)
        basis = plane_basis(up)
    return _Problem(
        np.ascontiguousarray(np.asarray(points_world, dtype=float).T),
        np.array([[stereo.cx], [stereo.cy]]) - uv.T,
        np.array([[stereo.fx], [stereo.fy]]),
        params.huber_px,
        up,
        basis,
        transform,
    )


def _levenberg_marquardt(
    problem: _Problem, iterations: int, predictive: bool = False, linearize_last: bool = True
) -> None:
    """Up to ``iterations`` damped steps on ``problem`` (updated in place; see the module).

    With ``predictive``, a step whose predicted cost decrease is negligible is not tried.
    Without ``linearize_last``, the normal equations of ``problem`` are stale after an accepted
    last iteration (for a caller that linearizes again anyway).
    """
    damping = 1e-3
    converged_sq = CONVERGED_STEP_PX**2 * max(problem.points_world.shape[1], 1)
    dof = problem.normal.shape[0]
    diagonal = np.diag_indices(dof)
    ratio = PREDICTIVE_COST_RATIO if predictive else CONVERGED_COST_RATIO
    for iteration in range(iterations):
        normal, gradient, cost = problem.normal, problem.gradient, problem.cost
        damped = normal.copy()
        damped[diagonal] += damping * (normal[diagonal] + 1e-9)
        solved, step = cv2.solve(damped, -gradient[:, None], flags=cv2.DECOMP_CHOLESKY)
        if not solved:  # not positive definite: rank-deficient geometry
            break
        step = step.ravel()
        curvature = float(step @ normal @ step)  # squared reprojection change of the step [px²]
        small_step = curvature < converged_sq
        if predictive:
            # decrease of the cost Σ w‖r‖² predicted by the linearized model (weights frozen)
            predicted = -2.0 * float(gradient @ step) - curvature
            if small_step or predicted < ratio * cost:
                break  # at the minimum up to noise: the step would not matter
        candidate = _apply(problem.transform, step, problem.up, problem.basis)
        new = _evaluate(
            candidate, problem.points_world, problem.focal, problem.offset, problem.huber_px
        )
        if new[3] >= cost:
            if small_step:  # at the minimum up to noise: no smaller step would matter
                break
            damping *= 10.0
            continue
        small_step = small_step or cost - new[3] < ratio * cost
        problem.transform = candidate
        problem.points, problem.residual, problem.weights, problem.cost = new
        if not linearize_last and (small_step or iteration == iterations - 1):
            break
        problem.linearize()
        damping *= 0.3
        if small_step:
            break


def _finish(problem: _Problem, params: PoseParams) -> tuple[np.ndarray, np.ndarray, float]:
    """The refined transform, its (6, 6) local-frame covariance and the RMS error [px]."""
    count = problem.points_world.shape[1]
    dof = problem.normal.shape[0]
    sigma_sq = max(problem.cost / max(2 * count - dof, 1), params.min_sigma_px**2)
    inverted, inverse = cv2.invert(problem.normal, flags=cv2.DECOMP_CHOLESKY)
    covariance_params = sigma_sq * inverse
    if not inverted or not np.isfinite(covariance_params.sum()):  # a NaN or inf anywhere
        covariance_params = np.eye(dof) * SINGULAR_VARIANCE
    mapping = problem.mapping
    if mapping is None:
        covariance = covariance_params
    else:  # orthonormal columns: the fixed directions are the complement of their span
        projector = np.eye(6) - mapping @ mapping.T
        covariance = mapping @ covariance_params @ mapping.T + params.fixed_dof_variance * projector
    covariance = 0.5 * (covariance + covariance.T)
    transform = problem.transform.copy()  # products of exact rotations drift: re-project
    transform[:3, :3] = cv2.Rodrigues(cv2.Rodrigues(transform[:3, :3])[0])[0]
    residual = problem.residual
    rms = float(np.sqrt(np.vdot(residual, residual) / count)) if count else 0.0
    return transform, covariance, rms


def refine_pose(
    transform: np.ndarray,
    points_world: np.ndarray,
    uv: np.ndarray,
    stereo: RectifiedStereo,
    params: PoseParams,
    max_iterations: int | None = None,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Levenberg–Marquardt on the Huber-weighted reprojection error.

    Args:
        transform: (4, 4) initial ``world_M_camera``.
        points_world: (K, 3) world points [m].
        uv: (K, 2) observed left pixels [px].
        stereo: Camera intrinsics.
        params: Refinement parameters (mode, at most ``lm_iterations`` iterations, Huber
            threshold, residual floor of the covariance).
        max_iterations: Iteration limit instead of ``params.lm_iterations`` (None: that) [-].

    Returns:
        The refined (4, 4) transform, the (6, 6) local-frame covariance and the RMS error [px].
    """
    problem = _problem(transform, points_world, uv, stereo, params)
    iterations = params.lm_iterations if max_iterations is None else max_iterations
    _levenberg_marquardt(problem, iterations)
    return _finish(problem, params)


def refine_pose_on_inliers(
    transform: np.ndarray,
    points_world: np.ndarray,
    uv: np.ndarray,
    stereo: RectifiedStereo,
    params: PoseParams,
    start_iterations: int,
    min_depth_m: float,
) -> tuple[np.ndarray, np.ndarray, float, np.ndarray, int]:
    """Robust start on all the points, then a full refinement on its reprojection inliers.

    ``start_iterations`` Levenberg–Marquardt iterations on every point (Huber-weighted) give a
    pose whose inliers (reprojecting within ``params.inlier_threshold_px``, more than
    ``min_depth_m`` in front) are refined with up to ``params.lm_iterations`` more; like
    :func:`refine_pose` twice with the inlier selection between, without evaluating the
    inliers again at the start of the second, and with the predictive stopping test (see the
    module).

    Args:
        transform: (4, 4) initial ``world_M_camera``.
        points_world: (K, 3) world points [m].
        uv: (K, 2) observed left pixels [px].
        stereo: Camera intrinsics.
        params: Refinement parameters and the inlier threshold.
        start_iterations: Iterations of the robust start [-].
        min_depth_m: Depth in front of the camera an inlier must exceed [m].

    Returns:
        The refined (4, 4) transform, its (6, 6) local-frame covariance, the RMS error of the
        refined points [px], the (K,) inlier mask at the refined pose, and the number of
        inliers of the robust start (when below 3, the start is returned unrefined, with a
        covariance of ``SINGULAR_VARIANCE``).
    """
    problem = _problem(transform, points_world, uv, stereo, params)
    _levenberg_marquardt(problem, start_iterations, predictive=True, linearize_last=False)
    threshold_sq = params.inlier_threshold_px**2
    max_inverse_depth = 1.0 / min_depth_m
    selected = (np.einsum("ik,ik->k", problem.residual, problem.residual) < threshold_sq) & (
        problem.points[2] < max_inverse_depth
    )
    start_count = int(selected.sum())
    if start_count < 3:
        transform, _, rms = _finish(problem, params)
        return transform, np.eye(6) * SINGULAR_VARIANCE, rms, selected, start_count
    inliers = problem.subset(selected)
    _levenberg_marquardt(inliers, params.lm_iterations, predictive=True)
    transform, covariance, rms = _finish(inliers, params)
    points, residual, _, _ = _evaluate(
        inliers.transform, problem.points_world, problem.focal, problem.offset, problem.huber_px
    )
    final = (np.einsum("ik,ik->k", residual, residual) < threshold_sq) & (
        points[2] < max_inverse_depth
    )
    return transform, covariance, rms, final, start_count
