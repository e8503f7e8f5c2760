"""Parameter sets: outdoor stereo (KITTI-like) scaled to the image resolution, and indoor."""

from __future__ import annotations

import dataclasses

from localization.features import FeatureParams
from localization.frame import FrontendParams
from localization.localizer import LocalizerParams
from localization.map_builder import MappingParams
from localization.matching import MatchParams
from localization.pose import PoseParams
from localization.slam import SlamParams
from localization.stereo import StereoParams


def kitti_params(
    scale: float = 1.0, depth_method: str = "block_matching", on_demand: bool = True
) -> tuple[MappingParams, LocalizerParams]:
    """Mapping and localization parameters for KITTI images resized by ``scale`` [-].

    Full resolution (1226 × 370 px) uses three pyramid levels and 1200 corners; about 320 px wide
    (scale ≈ 0.26) uses two levels and 500 corners. Windows and thresholds scale with the image.
    KITTI's world frame is the first camera's optical frame, so "up" is −y. ``depth_method`` is
    the mapping's and the localizer's. With ``on_demand`` the localizer computes depths only when
    tracking needs them (block matching: once per frame, when the first is asked for) and VO uses
    ``VO_LANDMARKS`` previous features; the sub-pixel refinement stays eager (deferring it loses
    matches on KITTI's 320 × 97 px images) and so does sparse epipolar depth (it re-localizes
    less reliably than block matching on this clip). Without, it runs the mapping's front end.
    """
    full = scale >= 0.75
    frontend = FrontendParams(
        features=FeatureParams(
            num_levels=3 if full else 2,
            max_features=1200 if full else 500,
            border_px=12 if full else 10,
        ),
        stereo=StereoParams(method=depth_method, min_depth_m=3.0),
    )
    match = MatchParams(
        search_radius_px=30.0 * max(scale, 0.4), refine_radius_px=4.0 * max(scale, 0.5)
    )
    pose = PoseParams(
        up_axis_world=(0.0, -1.0, 0.0),
        inlier_threshold_px=2.0 * max(scale, 0.5),
        min_sigma_px=0.3 * scale,
    )
    mapping = MappingParams(frontend=frontend, match=match)
    localizer = LocalizerParams(frontend=frontend, match=match, pose=pose)
    if on_demand:
        lazy = dataclasses.replace(frontend, on_demand=True, subpixel_on_demand=False)
        localizer = dataclasses.replace(localizer, frontend=lazy, vo_landmarks=VO_LANDMARKS)
    return mapping, localizer


VO_LANDMARKS = 250  # previous-frame features used by visual odometry (on demand) [-]
INDOOR_FIRST_PASS_POINTS = 300  # landmarks of tracking's wide first pass indoors (on demand) [-]
INDOOR_VISIBLE_POINTS = 600  # predicted-visible map points tracked indoors (on demand) [-]


def kitti_slam_params(scale: float = 1.0) -> SlamParams:
    """SLAM map-building parameters for KITTI images resized by ``scale`` [-]."""
    mapping, localizer = kitti_params(scale)
    return SlamParams(mapping=mapping, pose=localizer.pose)


def indoor_params(
    max_features: int = 500, pose_mode: str = "6dof", on_demand: bool = True
) -> tuple[MappingParams, LocalizerParams]:
    """Mapping and localization parameters for indoor head-camera images (320 × 240 px, 90° FOV).

    Two pyramid levels and ``max_features`` corners; depths of 0.3–10 m (a room seen from a
    0.144 m baseline); the world's up axis is +z. ``pose_mode="3dof"`` estimates only x, y and
    yaw, the rest coming from the predicted pose (the robot's kinematics). With ``on_demand``
    the localizer takes the fast path (see the comment in the body); without, the mapping's
    front end on every feature.
    """
    frontend = FrontendParams(
        features=FeatureParams(
            num_levels=2, max_features=max_features, border_px=8, min_distance_px=4.0
        ),
        stereo=StereoParams(min_depth_m=0.3, max_depth_m=10.0),
    )
    match = MatchParams(search_radius_px=20.0, refine_radius_px=3.0)
    mapping = MappingParams(frontend=frontend, match=match, max_point_depth_m=8.0)
    pose = PoseParams(
        mode=pose_mode,
        up_axis_world=(0.0, 0.0, 1.0),
        min_inliers=10,
        first_pass_refinements=1 if on_demand else 2,
    )
    localizer = LocalizerParams(frontend=frontend, match=match, pose=pose)
    if not on_demand:
        return mapping, localizer
    # the measured choices of three recorded demo runs (seeds 0-2): sparse epipolar depth of
    # the RANSAC samples, deferred sub-pixel refinement, a strided 300-landmark first pass and
    # the 600 best-ranked visible points localize as accurately as the eager front end on all
    # 1500, at about half the compute
    lazy = dataclasses.replace(
        frontend, stereo=dataclasses.replace(frontend.stereo, method="epipolar"), on_demand=True
    )
    return mapping, dataclasses.replace(
        localizer,
        frontend=lazy,
        match=dataclasses.replace(match, first_pass_points=INDOOR_FIRST_PASS_POINTS),
        visibility=dataclasses.replace(localizer.visibility, max_points=INDOOR_VISIBLE_POINTS),
        vo_landmarks=VO_LANDMARKS,
    )


def indoor_slam_params(
    max_features: int = 500,
    keyframe_translation_m: float = 0.15,
    local_keyframes: int = 3,
) -> SlamParams:
    """SLAM parameters for indoor head-camera images (see :func:`indoor_params`).

    Args:
        max_features: Corners per image [-].
        keyframe_translation_m: Camera motion that makes a keyframe [m].
        local_keyframes: Keyframes of the tracked local map and of the adjustment window [-].
    """
    mapping, _ = indoor_params(max_features)
    return SlamParams(
        mapping=mapping,
        pose=PoseParams(up_axis_world=(0.0, 0.0, 1.0)),
        keyframe_translation_m=keyframe_translation_m,
        keyframe_rotation_rad=0.1,
        local_keyframes=local_keyframes,
    )
