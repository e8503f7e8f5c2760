"""Front end: from a rectified stereo pair to features with descriptors and stereo 3D points."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from localization.camera import RectifiedStereo
from localization.descriptor import DescriptorParams, describe, haar_integral
from localization.features import FeatureParams, build_pyramid, detect_corners
from localization.stereo import StereoParams, feature_disparity


@dataclass(frozen=True)
class FrontendParams:
    """Parameters of the feature front end (detector, descriptor, stereo depth)."""

    features: FeatureParams = field(default_factory=FeatureParams)
    descriptor: DescriptorParams = field(default_factory=DescriptorParams)
    stereo: StereoParams = field(default_factory=StereoParams)


@dataclass(frozen=True)
class Frame:
    """Features of one stereo pair.

    Attributes:
        uv: (N, 2) left-image positions [px].
        level: (N,) pyramid level of each feature [-].
        descriptors: (N, 16) float32 unit descriptors.
        disparity: (N,) stereo disparity [px]; 0 where no depth.
        points_camera: (N, 3) stereo points in the left camera frame [m]; zero rows where no depth.
        has_depth: (N,) whether the feature has a stereo point.
        timings_s: Compute time of each stage [s].
    """

    uv: np.ndarray
    level: np.ndarray
    descriptors: np.ndarray
    disparity: np.ndarray
    points_camera: np.ndarray
    has_depth: np.ndarray
    timings_s: dict[str, float] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.uv)


def extract_frame(
    left: np.ndarray, right: np.ndarray, stereo: RectifiedStereo, params: FrontendParams
) -> Frame:
    """Detect, describe and triangulate the features of a rectified pair.

    Args:
        left: (H, W) uint8 rectified left image (already checked against ``stereo``).
        right: (H, W) uint8 rectified right image.
        stereo: The rectified rig.
        params: Front-end parameters.

    Returns:
        The frame's features; possibly empty (textureless or black images).
    """
    start = time.perf_counter()
    pyramid = build_pyramid(left, params.features.num_levels)
    corners = detect_corners(pyramid, params.features)
    margin = params.descriptor.margin_px
    keep = np.ones(len(corners.uv), dtype=bool)
    for index, image in enumerate(pyramid):
        at_level = corners.level == index
        height, width = image.shape
        uv_level = corners.uv_level
        keep &= ~at_level | (
            (uv_level[:, 0] >= margin)
            & (uv_level[:, 0] <= width - 1 - margin)
            & (uv_level[:, 1] >= margin)
            & (uv_level[:, 1] <= height - 1 - margin)
        )
    uv, level, uv_level = corners.uv[keep], corners.level[keep], corners.uv_level[keep]
    detected = time.perf_counter()
    integrals = [haar_integral(image, params.descriptor.haar_px) for image in pyramid]
    descriptors = describe(integrals, uv_level, level, params.descriptor)
    described = time.perf_counter()
    disparity = feature_disparity(left, right, uv, stereo, params.stereo)
    has_depth = disparity > 0
    points = np.zeros((len(uv), 3))
    if np.any(has_depth):
        points[has_depth] = stereo.backproject(uv[has_depth], disparity[has_depth])
    done = time.perf_counter()
    timings = {
        "detect_s": detected - start,
        "describe_s": described - detected,
        "depth_s": done - described,
    }
    return Frame(uv, level, descriptors, disparity, points, has_depth, timings)
