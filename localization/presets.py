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
from localization.tracking import PredictedTrackParams


def kitti_params(
    scale: float = 1.0, depth_method: str | None = None, on_demand: bool = True
) -> tuple[MappingParams, LocalizerParams]:
    """Mapping and localization parameters for KITTI images resized by ``scale`` [-].

    Full resolution (1226 × 370 px) uses three pyramid levels and 1200 corners; about 320 px wide
    (scale ≈ 0.26) uses two levels and 500 corners. Windows and thresholds scale with the image.
    KITTI's world frame is the first camera's optical frame, so "up" is −y. ``depth_method`` is
    the mapping's and the localizer's (None: ``KITTI_DEPTH_METHOD``, see there). With
    ``on_demand`` the localizer computes depths only when tracking needs them (block matching:
    once per frame, when the first is asked for; epipolar: per feature) and VO uses
    ``VO_LANDMARKS`` previous features; the sub-pixel refinement stays eager (deferring it loses
    matches on KITTI's 320 × 97 px images). Without, it runs the mapping's front end.
    ``cornerSubPix`` runs ``KITTI_SUBPIXEL_ITERATIONS`` iteration(s) per corner (see there).
    Either way, a frame following a tracked one takes the fast path
    (:func:`localization.tracking.track_predicted`) unless its tests fail.
    """
    full = scale >= 0.75
    depth_method = KITTI_DEPTH_METHOD if depth_method is None else depth_method
    frontend = FrontendParams(
        features=FeatureParams(
            num_levels=3 if full else 2,
            max_features=1200 if full else 500,
            border_px=12 if full else 10,
            subpixel_iterations=KITTI_SUBPIXEL_ITERATIONS,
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
    # the fast path's window covers the constant-velocity prediction's error (about 1-2 px at
    # 320 px wide, 4 times that at full resolution: measured); its RMS test is 3/4 of the inlier
    # threshold (the two-pass path's inliers: 0.5-0.6 px at 320 px, 0.9-1.25 px at full); it
    # tracks the points of the visibility's 4 nearest keyframes: with the compiled refinement
    # and matching, 2 keyframes would save only 0.03-0.06 ms of the 0.55-0.65 ms of pose per
    # frame at 320 px for a median of 2.16 against 1.88 cm (at full resolution 0.35 of 1.6 ms,
    # for 0.78 against 0.80 cm; measured on bench/localization.py's clip)
    fast_track = PredictedTrackParams(
        enabled=True,
        radius_px=FAST_RADIUS_FULL_PX * max(scale, 0.25),
        max_rms_px=0.75 * pose.inlier_threshold_px,
    )
    mapping = MappingParams(frontend=frontend, match=match)
    localizer = LocalizerParams(frontend=frontend, match=match, pose=pose, fast_track=fast_track)
    if on_demand:
        lazy = dataclasses.replace(frontend, on_demand=True, subpixel_on_demand=False)
        localizer = dataclasses.replace(localizer, frontend=lazy, vo_landmarks=VO_LANDMARKS)
    return mapping, localizer


FAST_RADIUS_FULL_PX = 16.0  # fast-path window radius on full-resolution KITTI images [px]
#: Feature depth on KITTI, measured on the bench's clip (map from the even frames, the odd ones
#: localized): the sparse epipolar search is the faster one where depth is computed (0.85
#: against 1.2 ms per frame at 320 px, 14 against 30 ms at full resolution; SLAM at full
#: resolution 7.9 against 13.9 s) and about as accurate: localization at 320 px 1.88 / 5.00 cm
#: median / max against 2.85 / 7.88 cm, at full resolution 0.80 / 4.17 against 0.69 / 8.06 cm;
#: the SLAM map at full resolution drifts 0.74 % against 0.99 % (max 44 against 59 cm), at
#: 320 px (every frame) 1.66 % against 1.25 % (median 40 against 45 cm). Its maps hold fewer
#: points (1919 against 2711 at 320 px), so a fast-path frame costs the same with either.
KITTI_DEPTH_METHOD = "epipolar"
#: ``cornerSubPix`` iterations on KITTI, measured on the bench's clip: one step instead of ten
#: makes the 320 px localizer about 25 % faster (2.0 against 2.6 ms per frame on a slow spell of
#: the host, the detector's time halves) for a median error of 1.88 instead of 2.79 cm there
#: (max 5.0 against 4.9 cm), and 0.80 instead of 0.82 cm at full resolution. On synthetic
#: corners with known positions one step has a larger median error (0.17 against 0.11 px) and a
#: smaller p90 (0.34 against 0.38 px). The indoor preset keeps the default 10: one step there
#: worsened the demo's final error on 2 of 3 seeds.
KITTI_SUBPIXEL_ITERATIONS = 1
VO_LANDMARKS = 250  # previous-frame features used by visual odometry (on demand) [-]
INDOOR_FIRST_PASS_POINTS = 300  # landmarks of tracking's wide first pass indoors (on demand) [-]
INDOOR_VISIBLE_POINTS = 600  # predicted-visible map points tracked indoors (on demand) [-]
INDOOR_FAST_RADIUS_PX = 4.0  # fast-path window radius indoors (odometry prediction) [px]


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
    the localizer takes the on-demand front end (see the comment in the body); without, the
    mapping's front end on every feature. Either way a frame following a tracked one takes the
    prediction-guided fast path (:func:`localization.tracking.track_predicted`) unless its
    tests fail.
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
    # the fast path with a 4 px window: on the demo (seeds 0-2) lower mean and max localization
    # errors than the two-pass path alone, at about 1.5 times its rate (measured); 6 px: higher
    fast_track = PredictedTrackParams(
        enabled=True, radius_px=INDOOR_FAST_RADIUS_PX, max_rms_px=0.75 * pose.inlier_threshold_px
    )
    localizer = LocalizerParams(frontend=frontend, match=match, pose=pose, fast_track=fast_track)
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
