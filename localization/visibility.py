"""Visibility prediction (after Alcantarilla et al.): which map points the camera should see.

The keyframes nearest to the predicted pose under ``‖Δt‖ + w · angle(viewing directions)`` vote
for the points they observed; keyframes looking more than ``max_view_angle_rad`` away from the
predicted viewing direction never vote. Points seen by more of those keyframes rank first, and
only those projecting in front of the camera and inside the image are kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from localization.camera import RectifiedStereo
from localization.errors import ParameterError
from localization.prior_map import PriorMap


@dataclass(frozen=True)
class VisibilityParams:
    """Parameters of visibility prediction.

    Attributes:
        num_keyframes: Nearest keyframes consulted [-].
        angle_weight_m_per_rad: Weight of the viewing-direction angle in the distance [m/rad].
        max_view_angle_rad: Keyframes whose optical axis differs more are ignored [rad].
        max_points: Size of the selected subset [-].
        margin_px: Projections this far outside the image are still kept [px].
    """

    num_keyframes: int = 4
    angle_weight_m_per_rad: float = 2.0
    max_view_angle_rad: float = np.pi / 3
    max_points: int = 1500
    margin_px: float = 0.0

    def __post_init__(self) -> None:
        if self.num_keyframes < 1 or self.max_points < 1:
            raise ParameterError("num_keyframes and max_points must be >= 1")
        if self.angle_weight_m_per_rad < 0 or not 0 < self.max_view_angle_rad <= np.pi:
            raise ParameterError("angle_weight_m_per_rad >= 0 and max_view_angle_rad in (0, pi]")


def keyframe_distances(
    prior_map: PriorMap, pose: np.ndarray, params: VisibilityParams
) -> np.ndarray:
    """Distance [m] of each keyframe to a ``world_M_camera`` pose; inf when facing away."""
    translation = np.linalg.norm(prior_map.keyframe_poses[:, :3, 3] - pose[:3, 3], axis=1)
    cos_angle = np.clip(prior_map.keyframe_poses[:, :3, 2] @ pose[:3, 2], -1.0, 1.0)
    angle = np.arccos(cos_angle)
    distance = translation + params.angle_weight_m_per_rad * angle
    return np.where(angle <= params.max_view_angle_rad, distance, np.inf)


def nearest_keyframes(
    prior_map: PriorMap, pose: np.ndarray, params: VisibilityParams
) -> np.ndarray:
    """Indices of up to ``num_keyframes`` nearest keyframes not facing away, nearest first."""
    distance = keyframe_distances(prior_map, pose, params)
    order = np.argsort(distance)[: params.num_keyframes]
    return order[np.isfinite(distance[order])]


def predict_visible_points(
    prior_map: PriorMap, pose: np.ndarray, stereo: RectifiedStereo, params: VisibilityParams
) -> tuple[np.ndarray, np.ndarray]:
    """Select the most promising map points for a predicted camera pose.

    Args:
        prior_map: The map.
        pose: (4, 4) predicted ``world_M_camera``.
        stereo: Camera intrinsics and image size.
        params: Selection parameters.

    Returns:
        (indices, uv): (S,) map point indices, best first, and their (S, 2) projections [px].
    """
    keyframes = nearest_keyframes(prior_map, pose, params)
    seen = prior_map.points_of_keyframes(keyframes)
    if seen.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 2))
    votes = np.bincount(seen, minlength=prior_map.num_points)
    candidates = np.flatnonzero(votes)
    points_camera = (prior_map.points_world[candidates] - pose[:3, 3]) @ pose[:3, :3]
    in_front = points_camera[:, 2] > 0.1
    candidates, points_camera = candidates[in_front], points_camera[in_front]
    uv = stereo.project(points_camera)
    margin = params.margin_px
    inside = (
        (uv[:, 0] >= -margin)
        & (uv[:, 0] <= stereo.width - 1 + margin)
        & (uv[:, 1] >= -margin)
        & (uv[:, 1] <= stereo.height - 1 + margin)
    )
    candidates, uv, depth = candidates[inside], uv[inside], points_camera[inside, 2]
    order = np.lexsort((depth, -votes[candidates]))[: params.max_points]
    return candidates[order], uv[order]
