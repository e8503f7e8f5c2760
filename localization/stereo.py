"""Disparity of left-image features on a rectified pair.

Two methods, selected by ``StereoParams.method``:

* ``"epipolar"``: per-feature search along the epipolar line (same row of the right image) by
  zero-mean sum of absolute differences over a square patch, vectorized over all features and
  disparities, with a uniqueness test and parabolic sub-pixel refinement;
* ``"block_matching"``: OpenCV's dense ``StereoBM`` disparity map, sampled at the features.

``bench/localization.py`` measures both on KITTI: block matching is 3-5x faster (1.9 vs 9.5 ms
per 320 px frame) at comparable accuracy (the epipolar search has a lower median but wild outliers
at 320 px), so block matching is the default.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from localization.camera import RectifiedStereo
from localization.errors import ParameterError

DEPTH_METHODS = ("epipolar", "block_matching")


@dataclass(frozen=True)
class StereoParams:
    """Parameters of the feature-depth computation.

    Attributes:
        method: One of ``DEPTH_METHODS``.
        min_depth_m: Nearest accepted depth [m] (sets the largest searched disparity).
        max_depth_m: Farthest accepted depth [m] (sets the smallest searched disparity).
        patch_px: Side of the (odd) matching patch [px].
        max_mean_abs_diff: Largest accepted mean absolute difference per pixel [gray levels].
        uniqueness: The second-best cost (beyond ±1 px) must exceed the best by this fraction [-].
    """

    method: str = "block_matching"
    min_depth_m: float = 1.0
    max_depth_m: float = 80.0
    patch_px: int = 7
    max_mean_abs_diff: float = 12.0
    uniqueness: float = 0.1

    def __post_init__(self) -> None:
        if self.method not in DEPTH_METHODS:
            raise ParameterError(f"unknown depth method {self.method!r}; valid: {DEPTH_METHODS}")
        if not 0 < self.min_depth_m < self.max_depth_m:
            raise ParameterError(
                f"need 0 < min_depth_m < max_depth_m [m], got {self.min_depth_m}, "
                f"{self.max_depth_m}"
            )
        if self.patch_px < 3 or self.patch_px % 2 == 0:
            raise ParameterError(f"patch_px must be odd and >= 3, got {self.patch_px}")
        if self.max_mean_abs_diff <= 0 or self.uniqueness < 0:
            raise ParameterError("max_mean_abs_diff must be > 0 and uniqueness >= 0")

    def disparity_range_px(self, stereo: RectifiedStereo) -> tuple[float, float]:
        """(min, max) searched disparity [px] of a rig, capped at half the image width."""
        focal_baseline = stereo.fx * stereo.baseline_m
        d_max = min(focal_baseline / self.min_depth_m, stereo.width / 2.0)
        d_min = min(focal_baseline / self.max_depth_m, d_max / 2.0)
        return d_min, d_max


def feature_disparity(
    left: np.ndarray,
    right: np.ndarray,
    uv: np.ndarray,
    stereo: RectifiedStereo,
    params: StereoParams,
) -> np.ndarray:
    """Disparity [px] of each left feature; 0 where no reliable match exists.

    Args:
        left: (H, W) rectified left image, uint8.
        right: (H, W) rectified right image, uint8.
        uv: (N, 2) left feature positions [px].
        stereo: The rectified rig (sets the disparity range from the depth range).
        params: Search parameters.

    Returns:
        (N,) disparities ``u_left - u_right`` [px], 0 for invalid features.
    """
    if len(uv) == 0:
        return np.zeros(0)
    d_min, d_max = params.disparity_range_px(stereo)
    if params.method == "block_matching":
        return _block_matching_disparity(left, right, uv, d_min, d_max, params)
    return _epipolar_disparity(left, right, uv, d_min, d_max, params)


def _epipolar_disparity(
    left: np.ndarray,
    right: np.ndarray,
    uv: np.ndarray,
    min_disparity_px: float,
    max_disparity_px: float,
    params: StereoParams,
) -> np.ndarray:
    height, width = left.shape
    radius = params.patch_px // 2
    d_max = int(np.ceil(max_disparity_px))
    d_min = int(np.floor(min_disparity_px))
    centre = np.rint(uv).astype(np.int64)
    centre[:, 0] = np.clip(centre[:, 0], radius, width - 1 - radius)
    centre[:, 1] = np.clip(centre[:, 1], radius, height - 1 - radius)
    patch = np.arange(-radius, radius + 1)
    rows = centre[:, 1, None] + patch  # (N, p)
    cols_left = centre[:, 0, None] + patch
    left_f = left.astype(np.float32)
    right_f = right.astype(np.float32)
    left_patch = left_f[rows[:, :, None], cols_left[:, None, :]]  # (N, p, p)
    left_patch -= left_patch.mean(axis=(1, 2), keepdims=True)
    strip_cols = centre[:, 0, None] + np.arange(-d_max - radius, -d_min + radius + 1)
    valid_col = strip_cols >= 0
    strip = right_f[rows[:, :, None], np.clip(strip_cols, 0, width - 1)[:, None, :]]  # (N, p, S)
    windows = np.lib.stride_tricks.sliding_window_view(strip, params.patch_px, axis=2)
    # windows: (N, p, D, p) with D = d_max - d_min + 1; window j <-> disparity d_max - j
    window_mean = windows.mean(axis=(1, 3))  # (N, D)
    costs = np.abs(windows - window_mean[:, None, :, None] - left_patch[:, :, None, :]).sum(
        axis=(1, 3)
    )
    first_valid = np.argmax(valid_col, axis=1)  # windows starting before col 0 are invalid
    window_index = np.arange(costs.shape[1])
    costs[window_index[None, :] < first_valid[:, None]] = np.inf
    best = np.argmin(costs, axis=1)
    rows_n = np.arange(len(uv))
    best_cost = costs[rows_n, best]
    masked = costs.copy()
    for shift in (-1, 0, 1):
        masked[rows_n, np.clip(best + shift, 0, costs.shape[1] - 1)] = np.inf
    second = masked.min(axis=1)
    inner = (best > 0) & (best < costs.shape[1] - 1)
    prev_cost = costs[rows_n, np.clip(best - 1, 0, None)]
    next_cost = costs[rows_n, np.clip(best + 1, None, costs.shape[1] - 1)]
    curvature = prev_cost - 2.0 * best_cost + next_cost
    with np.errstate(invalid="ignore", divide="ignore"):
        offset = np.where(inner & (curvature > 0), 0.5 * (prev_cost - next_cost) / curvature, 0.0)
    offset = np.clip(np.nan_to_num(offset, nan=0.0, posinf=0.0, neginf=0.0), -0.5, 0.5)
    disparity = (d_max - (best + offset)) + (uv[:, 0] - centre[:, 0])
    area = params.patch_px**2
    good = (
        np.isfinite(best_cost)
        & inner
        & (best_cost <= params.max_mean_abs_diff * area)
        & (second >= best_cost * (1.0 + params.uniqueness))
        & (disparity >= min_disparity_px)
        & (np.abs(uv[:, 0] - centre[:, 0]) <= 0.5)
        & (np.abs(uv[:, 1] - centre[:, 1]) <= 0.5)
    )
    return np.where(good, disparity, 0.0)


def _block_matching_disparity(
    left: np.ndarray,
    right: np.ndarray,
    uv: np.ndarray,
    min_disparity_px: float,
    max_disparity_px: float,
    params: StereoParams,
) -> np.ndarray:
    num_disparities = int(np.ceil(max_disparity_px / 16.0)) * 16
    block = max(5, params.patch_px | 1)
    matcher = cv2.StereoBM_create(numDisparities=num_disparities, blockSize=block)
    matcher.setUniquenessRatio(round(params.uniqueness * 100))
    matcher.setTextureThreshold(10)
    disparity_map = matcher.compute(left, right).astype(np.float32) / 16.0
    cols = np.clip(np.rint(uv[:, 0]).astype(np.int64), 0, left.shape[1] - 1)
    rows = np.clip(np.rint(uv[:, 1]).astype(np.int64), 0, left.shape[0] - 1)
    disparity = disparity_map[rows, cols].astype(np.float64)
    return np.where(disparity >= min_disparity_px, disparity, 0.0)
