"""Multi-scale Harris corners on an image pyramid (OpenCV ``goodFeaturesToTrack``)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from localization.errors import ParameterError


@dataclass(frozen=True)
class FeatureParams:
    """Parameters of the multi-scale Harris detector.

    Attributes:
        num_levels: Pyramid levels (each halves the resolution with ``cv2.pyrDown``) [-].
        max_features: Total corner budget over all levels, split in proportion to level area [-].
        quality_level: Minimum Harris response relative to the best one of the level [-].
        min_distance_px: Minimum distance between corners of one level, in level pixels [px].
        harris_k: Harris detector free parameter k [-].
        block_size_px: Harris neighbourhood size [px].
        subpixel: Refine level-0 corners with ``cv2.cornerSubPix``.
        border_px: Corners closer than this to the border (in level pixels) are dropped [px];
            must cover the descriptor window (see ``DescriptorParams.margin_px``).
    """

    num_levels: int = 3
    max_features: int = 1200
    quality_level: float = 0.001
    min_distance_px: float = 5.0
    harris_k: float = 0.04
    block_size_px: int = 3
    subpixel: bool = True
    border_px: int = 12

    def __post_init__(self) -> None:
        if not 1 <= self.num_levels <= 6:
            raise ParameterError(f"num_levels must be in 1..6, got {self.num_levels}")
        if self.max_features < 8:
            raise ParameterError(f"max_features must be >= 8, got {self.max_features}")
        if not 0.0 < self.quality_level < 1.0:
            raise ParameterError(f"quality_level must be in (0, 1), got {self.quality_level}")
        if self.min_distance_px < 1 or self.block_size_px < 2 or self.border_px < 1:
            raise ParameterError("min_distance_px >= 1, block_size_px >= 2, border_px >= 1 needed")


@dataclass(frozen=True)
class Corners:
    """Corners detected on a pyramid.

    Attributes:
        uv: (N, 2) positions in level-0 pixels [px].
        level: (N,) pyramid level of each corner [-].
        uv_level: (N, 2) positions in the pixels of their own level [px].
    """

    uv: np.ndarray
    level: np.ndarray
    uv_level: np.ndarray


def build_pyramid(image: np.ndarray, num_levels: int) -> list[np.ndarray]:
    """Gaussian pyramid of an (H, W) image: level l is 2**l times smaller."""
    pyramid = [image]
    for _ in range(num_levels - 1):
        if min(pyramid[-1].shape) < 16:
            break
        pyramid.append(cv2.pyrDown(pyramid[-1]))
    return pyramid


_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 10, 0.03)


def refine_corners(image: np.ndarray, uv: np.ndarray, border_px: int) -> np.ndarray:
    """Sub-pixel positions (``cv2.cornerSubPix``) of (N, 2) level-0 corners of an image [px].

    A corner whose refinement leaves the ``border_px`` frame keeps its input position.
    """
    if len(uv) == 0:
        return np.array(uv, dtype=np.float64)
    height, width = image.shape
    found = cv2.cornerSubPix(
        image, uv.astype(np.float32).reshape(-1, 1, 2), (3, 3), (-1, -1), _SUBPIX_CRITERIA
    )
    refined = found.reshape(-1, 2).astype(np.float64)
    inside = np.all(
        (refined >= border_px) & (refined <= [width - 1 - border_px, height - 1 - border_px]),
        axis=1,
    )
    return np.where(inside[:, None], refined, uv)


def detect_corners(
    pyramid: list[np.ndarray], params: FeatureParams, subpixel: bool | None = None
) -> Corners:
    """Detect Harris corners on every pyramid level.

    Args:
        pyramid: Levels from :func:`build_pyramid`, uint8.
        params: Detector parameters.
        subpixel: Refine the level-0 corners; ``params.subpixel`` if None (on-demand frames
            refine later, see :func:`refine_corners`).

    Returns:
        The corners of all levels, level 0 first.
    """
    areas = np.array([level.size for level in pyramid], dtype=float)
    budgets = np.maximum(4, np.round(params.max_features * areas / areas.sum())).astype(int)
    subpixel = params.subpixel if subpixel is None else subpixel
    uv_all, level_all, uv_level_all = [], [], []
    for index, image in enumerate(pyramid):
        height, width = image.shape
        border = params.border_px
        if width <= 2 * border + 2 or height <= 2 * border + 2:
            break
        mask = np.zeros_like(image)
        mask[border : height - border, border : width - border] = 255
        found = cv2.goodFeaturesToTrack(
            image,
            maxCorners=int(budgets[index]),
            qualityLevel=params.quality_level,
            minDistance=params.min_distance_px,
            mask=mask,
            blockSize=params.block_size_px,
            useHarrisDetector=True,
            k=params.harris_k,
        )
        if found is None:
            continue
        if subpixel and index == 0:
            found = cv2.cornerSubPix(image, found, (3, 3), (-1, -1), _SUBPIX_CRITERIA)
        uv_level = found.reshape(-1, 2).astype(np.float64)
        # keep refined corners inside the border
        inside = np.all(
            (uv_level >= border) & (uv_level <= [width - 1 - border, height - 1 - border]), axis=1
        )
        uv_level = uv_level[inside]
        factor = 2.0**index
        uv_all.append(uv_level * factor + (factor - 1.0) / 2.0)
        uv_level_all.append(uv_level)
        level_all.append(np.full(len(uv_level), index, dtype=np.int8))
    if not uv_all:
        empty = np.zeros((0, 2))
        return Corners(empty, np.zeros(0, dtype=np.int8), empty.copy())
    return Corners(np.concatenate(uv_all), np.concatenate(level_all), np.concatenate(uv_level_all))
