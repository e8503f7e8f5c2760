"""Pose of a frame against known landmarks: two-pass window matching and robust estimation.

Pass one matches the landmarks projected with a predicted pose (or an evenly strided subset of
them, ``MatchParams.first_pass_points``) inside a wide window and runs RANSAC +
Levenberg–Marquardt (:func:`localization.pose.estimate_pose`, with
``PoseParams.first_pass_refinements`` rounds). Pass two re-projects every landmark with that
pose, matches inside a narrow window and refines twice (the second time on the inliers of the
first). The returned counts always describe the correspondences of the returned pose, whichever
pass produced it.

On an on-demand frame (:class:`localization.frame.FrontendParams`), pass one computes the stereo
depth of at most ``frame.depth_samples`` matched features (a seeded random subset, the pool of the
RANSAC minimal sets), and pass two refines the sub-pixel positions of its matches only (when
deferred)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from localization.camera import RectifiedStereo
from localization.frame import Frame
from localization.matching import MatchParams, match_in_window
from localization.pose import PoseParams, PoseResult, estimate_pose, refine_pose


@dataclass(frozen=True)
class TrackResult:
    """Outcome of tracking one frame against landmarks.

    Attributes:
        pose: The pose estimate (``success`` False with a reason when refused).
        num_matches: Putative correspondences of the returned estimate [-].
        num_inliers: Inliers among them [-].
        point_index: (C,) landmark index of each inlier correspondence.
        feature_index: (C,) frame feature index of each inlier correspondence.
    """

    pose: PoseResult
    num_matches: int
    num_inliers: int
    point_index: np.ndarray
    feature_index: np.ndarray


def _result(pose: PoseResult, point_idx: np.ndarray, feature_idx: np.ndarray) -> TrackResult:
    inliers = pose.inliers if len(pose.inliers) == len(point_idx) else np.zeros(0, bool)
    return TrackResult(
        pose,
        len(point_idx),
        int(inliers.sum()) if pose.success else 0,
        point_idx[inliers] if len(inliers) else point_idx[:0],
        feature_idx[inliers] if len(inliers) else feature_idx[:0],
    )


def _match_from_pose(
    transform_camera_to_world: np.ndarray,
    points_world: np.ndarray,
    descriptors: np.ndarray,
    frame,
    tree,
    stereo,
    match,
    radius_px: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Match landmarks (L, 3) in front of a camera pose to the frame's features within a window.

    Returns:
        (landmark indices, feature indices) of the matches, each (M,).
    """
    pose = transform_camera_to_world
    points_camera = (points_world - pose[:3, 3]) @ pose[:3, :3]
    front = np.flatnonzero(points_camera[:, 2] > 0.1)
    point_idx, feature_idx = match_in_window(
        stereo.project(points_camera[front]),
        descriptors[front],
        tree,
        frame.descriptors,
        radius_px,
        match,
    )
    return front[point_idx], feature_idx


def track_landmarks(
    frame: Frame,
    tree: cKDTree,
    prediction: np.ndarray,
    points_world: np.ndarray,
    descriptors: np.ndarray,
    stereo: RectifiedStereo,
    match: MatchParams,
    pose_params: PoseParams,
) -> TrackResult:
    """Estimate ``world_M_camera`` of a frame from landmarks and a predicted pose.

    Args:
        frame: The frame's features and stereo points.
        tree: k-d tree over ``frame.uv``.
        prediction: (4, 4) predicted ``world_M_camera``.
        points_world: (L, 3) landmarks [m].
        descriptors: (L, 16) landmark descriptors.
        stereo: The rectified rig.
        match: Window radii and descriptor thresholds.
        pose_params: Robust estimation parameters.

    Returns:
        The estimate of the last pass that succeeded (pass one if pass two is refused).
    """
    subset = np.arange(len(points_world))
    if 0 < match.first_pass_points < len(subset):
        subset = subset[:: -(-len(subset) // match.first_pass_points)]
    point_idx, feature_idx = _match_from_pose(
        prediction,
        points_world[subset],
        descriptors[subset],
        frame,
        tree,
        stereo,
        match,
        match.search_radius_px,
    )
    point_idx = subset[point_idx]
    _compute_sampled_depth(frame, feature_idx, pose_params.seed)
    first = estimate_pose(
        points_world[point_idx],
        frame.uv[feature_idx],
        frame.points_camera[feature_idx],
        frame.has_depth[feature_idx],
        stereo,
        pose_params,
        prediction,
        max_refinements=pose_params.first_pass_refinements,
    )
    first_result = _result(first, point_idx, feature_idx)
    if not first.success:
        return first_result
    pose = first.transform_camera_to_world
    point_idx, feature_idx = _match_from_pose(
        pose,
        points_world,
        descriptors,
        frame,
        tree,
        stereo,
        match,
        match.refine_radius_px,
    )
    if len(point_idx) < pose_params.min_inliers:
        return first_result
    frame.refine_subpixel(feature_idx)
    matched_world, matched_uv = points_world[point_idx], frame.uv[feature_idx]
    refined, covariance, rms = refine_pose(pose, matched_world, matched_uv, stereo, pose_params)
    inliers = _reprojection_inliers(refined, matched_world, matched_uv, stereo, pose_params)
    if inliers.sum() < max(pose_params.min_inliers, first_result.num_inliers // 2):
        return first_result
    if not inliers.all():  # else the second refinement would start at its own optimum
        refined, covariance, rms = refine_pose(
            refined, matched_world[inliers], matched_uv[inliers], stereo, pose_params
        )
    return _result(PoseResult(True, refined, covariance, inliers, rms), point_idx, feature_idx)


def _compute_sampled_depth(frame: Frame, feature_idx: np.ndarray, seed: int) -> None:
    """Stereo depth of at most ``frame.depth_samples`` of the matched features (seeded subset)."""
    if len(feature_idx) > frame.depth_samples:
        rng = np.random.default_rng(seed)
        feature_idx = rng.choice(feature_idx, frame.depth_samples, replace=False)
    frame.compute_depth(feature_idx)


def _reprojection_inliers(
    pose: np.ndarray,
    points_world: np.ndarray,
    uv: np.ndarray,
    stereo: RectifiedStereo,
    pose_params: PoseParams,
) -> np.ndarray:
    """(K,) mask of the points in front reprojecting within the inlier threshold [px]."""
    camera = (points_world - pose[:3, 3]) @ pose[:3, :3]
    in_front = camera[:, 2] > 0.1
    camera[~in_front, 2] = 1.0  # any value: masked out below
    error_sq = np.sum((stereo.project(camera) - uv) ** 2, axis=1)
    return (error_sq < pose_params.inlier_threshold_px**2) & in_front
