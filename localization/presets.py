"""Parameter sets: outdoor stereo (KITTI-like) scaled to the image resolution, and indoor."""

from __future__ import annotations

import dataclasses
import math

from localization.features import FeatureParameters
from localization.frame import FrontendParameters
from localization.integrity import CovarianceModel, IntegrityParameters
from localization.localizer import LocalizerParameters
from localization.map_builder import MappingParameters
from localization.matching import MatchParameters
from localization.pose import PoseParameters
from localization.slam import SlamParameters
from localization.stereo import StereoParameters
from localization.tracking import PredictedTrackParameters


def kitti_params(
    scale: float = 1.0, depth_method: str | None = None, on_demand: bool = True
) -> tuple[MappingParameters, LocalizerParameters]:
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
    frontend = FrontendParameters(
        features=FeatureParameters(
            num_levels=3 if full else 2,
            max_features=1200 if full else 500,
            border_px=12 if full else 10,
            subpixel_iterations=KITTI_SUBPIXEL_ITERATIONS,
        ),
        stereo=StereoParameters(method=depth_method, min_depth_m=3.0),
    )
    match = MatchParameters(
        search_radius_px=30.0 * max(scale, 0.4), refine_radius_px=4.0 * max(scale, 0.5)
    )
    pose = PoseParameters(
        up_axis_world=(0.0, -1.0, 0.0),
        inlier_threshold_px=2.0 * max(scale, 0.5),
        min_sigma_px=0.3 * scale,
    )
    # the fast path's window covers the constant-velocity prediction's error, which scales with
    # the image; its RMS test is 3/4 of the inlier threshold (above the RMS of the two-pass
    # path's inliers); it tracks the points of the visibility's nearest keyframes (fewer saved
    # little time and lost accuracy on bench/localization.py's clip)
    fast_track = PredictedTrackParameters(
        radius_px=FAST_RADIUS_FULL_PX * max(scale, 0.25),
        max_rms_px=0.75 * pose.inlier_threshold_px,
    )
    mapping = MappingParameters(frontend=frontend, match=match)
    integrity = dataclasses.replace(
        KITTI_INTEGRITY,
        min_inliers=KITTI_TRUSTED_INLIERS_FULL if full else KITTI_TRUSTED_INLIERS_320,
    )
    localizer = LocalizerParameters(
        frontend=frontend, match=match, pose=pose, fast_track=fast_track, integrity=integrity
    )
    if on_demand:
        lazy = dataclasses.replace(frontend, on_demand=True, subpixel_on_demand=False)
        localizer = dataclasses.replace(localizer, frontend=lazy, vo_landmarks=VO_LANDMARKS)
    return mapping, localizer


#: The integrity monitor on KITTI, as ``bench/tune_localization.py`` fits it on frames 0–24 of
#: the clip (the repository's subset): the covariance model and the constant-velocity noise by
#: maximum likelihood, the coverage and depth thresholds below the smallest values seen there.
#: The same values at every resolution (the model is fitted on full-resolution and 320 px
#: frames together) but the fewest inliers of a trusted estimate (half the fewest seen at
#: that resolution, ``KITTI_TRUSTED_INLIERS_*``). The position limit is a third of the 0.10 m
#: alert limit (a 3σ protection level within it). ``bench/localization_robustness.py`` scores it
#: on cases whose frames 25–50 the procedure never saw. The separation test is off: with the
#: procedure's threshold (33.6) it fired on 2 of the bench's frames, both right, caught none of
#: its wrong ones (the wrong poses there are biased as a whole, their image halves agree) and cost
#: 200 µs per frame at 320 px, five times the other checks together (the bench's cost line).
KITTI_INTEGRITY = IntegrityParameters(
    covariance=CovarianceModel(scale=2.0, position_floor_m=0.0110, rotation_floor_rad=0.00070),
    max_position_sigma_m=0.10 / 3,
    max_heading_sigma_rad=0.01,
    min_occupied_cells=8,
    min_depth_ratio=1.93,
    motion_sigma_m=0.0,
    motion_sigma_per_m2=0.00150,
    motion_sigma_rad=0.00070,
    motion_sigma_rad_per_m2=0.0,
    separation_chi2=math.inf,
)
KITTI_TRUSTED_INLIERS_FULL = 54  # fewest inliers of a trusted estimate, three levels [-]
KITTI_TRUSTED_INLIERS_320 = 20  # the same with two levels (about 320 px wide) [-]
FAST_RADIUS_FULL_PX = 16.0  # fast-path window radius on full-resolution KITTI images [px]
#: Feature depth on KITTI: the sparse epipolar search, faster than block matching where depth
#: is computed and about as accurate (``bench/localization.py`` prints both methods' accuracy
#: and rates on the KITTI clip). Its maps hold fewer points, so a fast-path frame costs the same
#: with either.
KITTI_DEPTH_METHOD = "epipolar"
#: ``cornerSubPix`` iterations on KITTI: one step instead of ten makes the 320 px localizer
#: faster (the detector's time halves) and about as accurate on the bench's clip. The indoor
#: preset keeps the default 10: one step there worsened the demo's final error on some seeds.
KITTI_SUBPIXEL_ITERATIONS = 1
VO_LANDMARKS = 250  # previous-frame features used by visual odometry (on demand) [-]
#: The integrity monitor indoors, as ``bench/tune_localization.py --indoor`` fits it on the vision
#: runs of the demo's tuning seeds 100 and 101 (never on seeds 0-19, the ones ``sotnav demo
#: --seeds 20`` and ``bench/demo_seeds.py`` report): the covariance scale by maximum likelihood
#: of the x, y, yaw errors (the 3-DoF mode's; no floor fitted; NEES mean 2.81 on the fit's
#: frames, 3 if honest), half the fewest inliers seen (86) as the fewest of a trusted estimate,
#: the vision plugin's predicted pose with a heading noise of 0.08° per frame since the last
#: estimate (and none in position), the coverage and depth tests at the smallest values seen
#: less the margins (5 cells, a depth ratio of 1.29); no separation test (see the KITTI preset
#: for its cost).
INDOOR_INTEGRITY = IntegrityParameters(
    covariance=CovarianceModel(scale=3.48),
    max_position_sigma_m=0.10 / 3,
    min_inliers=43,
    min_occupied_cells=3,
    min_depth_ratio=1.08,
    prediction_sigma_m=0.0,
    prediction_sigma_rad=0.0014,
)
INDOOR_FIRST_PASS_POINTS = 300  # landmarks of tracking's wide first pass indoors (on demand) [-]
INDOOR_VISIBLE_POINTS = 600  # predicted-visible map points tracked indoors (on demand) [-]
INDOOR_FAST_RADIUS_PX = 4.0  # fast-path window radius indoors (odometry prediction) [px]


def kitti_slam_params(scale: float = 1.0) -> SlamParameters:
    """SLAM map-building parameters for KITTI images resized by ``scale`` [-]."""
    mapping, localizer = kitti_params(scale)
    return SlamParameters(mapping=mapping, pose=localizer.pose)


def indoor_params(
    max_features: int = 500, pose_mode: str = "6dof", on_demand: bool = True
) -> tuple[MappingParameters, LocalizerParameters]:
    """Mapping and localization parameters for indoor head-camera images (320 × 240 px, 90° FOV).

    Two pyramid levels and ``max_features`` corners; depths of 0.3–10 m (a room seen from a
    0.144 m baseline); the world's up axis is +z. ``pose_mode="3dof"`` estimates only x, y and
    yaw, the rest coming from the predicted pose (the robot's kinematics). With ``on_demand``
    the localizer takes the on-demand front end (see the comment in the body); without, the
    mapping's front end on every feature. Either way a frame following a tracked one takes the
    prediction-guided fast path (:func:`localization.tracking.track_predicted`) unless its
    tests fail.
    """
    frontend = FrontendParameters(
        features=FeatureParameters(
            num_levels=2, max_features=max_features, border_px=8, min_distance_px=4.0
        ),
        stereo=StereoParameters(min_depth_m=0.3, max_depth_m=10.0),
    )
    match = MatchParameters(search_radius_px=20.0, refine_radius_px=3.0)
    mapping = MappingParameters(frontend=frontend, match=match, max_point_depth_m=8.0)
    pose = PoseParameters(
        mode=pose_mode,
        up_axis_world=(0.0, 0.0, 1.0),
        min_inliers=10,
        first_pass_refinements=1 if on_demand else 2,
    )
    # the fast path with a 4 px window: on the demo (seeds 0-2) lower mean and max localization
    # errors than the two-pass path alone, at a higher rate; a 6 px window: higher errors
    fast_track = PredictedTrackParameters(
        radius_px=INDOOR_FAST_RADIUS_PX, max_rms_px=0.75 * pose.inlier_threshold_px
    )
    localizer = LocalizerParameters(
        frontend=frontend, match=match, pose=pose, fast_track=fast_track, integrity=INDOOR_INTEGRITY
    )
    if not on_demand:
        return mapping, localizer
    # the choices measured on recorded demo runs (seeds 0-2): sparse epipolar depth of the
    # RANSAC samples, deferred sub-pixel refinement, a strided first pass and the best-ranked
    # visible points localize as accurately as the eager front end on all of them, for less
    # compute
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
) -> SlamParameters:
    """SLAM parameters for indoor head-camera images (see :func:`indoor_params`).

    Args:
        max_features: Corners per image [-].
        keyframe_translation_m: Camera motion that makes a keyframe [m].
        local_keyframes: Keyframes of the tracked local map and of the adjustment window [-].
    """
    mapping, _ = indoor_params(max_features)
    return SlamParameters(
        mapping=mapping,
        pose=PoseParameters(up_axis_world=(0.0, 0.0, 1.0)),
        keyframe_translation_m=keyframe_translation_m,
        keyframe_rotation_rad=0.1,
        local_keyframes=local_keyframes,
    )
