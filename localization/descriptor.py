"""16-dim upright SURF-like descriptor computed from integral images.

For a feature at pyramid level l, the window of 2×2 sub-regions of ``subregion_px`` level pixels
is centred on the feature. Each sub-region contributes (Σdx, Σdy, Σ|dx|, Σ|dy|) of Haar-wavelet
responses of size ``haar_px``; the 16 numbers are normalized to unit length. The responses are
computed densely per level with one filter and summed over sub-regions with one integral image of
the four stacked response images, so a descriptor costs 9 lookups per channel. Haar wavelets sum
to zero, so the descriptor is invariant to a brightness offset; the normalization makes it
invariant to a contrast gain.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from localization.errors import ParameterError

DESCRIPTOR_SIZE = 16


@dataclass(frozen=True)
class DescriptorParams:
    """Parameters of the SURF-like descriptor.

    Attributes:
        subregion_px: Side of each of the 2×2 sub-regions, in pixels of the feature's level [px].
        haar_px: Side of the Haar wavelets (even), in level pixels [px].
    """

    subregion_px: int = 8
    haar_px: int = 2

    def __post_init__(self) -> None:
        if self.subregion_px < 2:
            raise ParameterError(f"subregion_px must be >= 2, got {self.subregion_px}")
        if self.haar_px < 2 or self.haar_px % 2:
            raise ParameterError(f"haar_px must be even and >= 2, got {self.haar_px}")

    @property
    def margin_px(self) -> int:
        """Distance to the image border a feature needs for its window [level px]."""
        return self.subregion_px + self.haar_px // 2 + 1


def haar_integral(image: np.ndarray, haar_px: int) -> np.ndarray:
    """Integral image of the dense Haar responses (dx, dy, |dx|, |dy|) of an (H, W) image.

    The four response images are stacked vertically (channel c in rows ``c·H .. c·H + H − 1``)
    and integrated as one single-channel image, which OpenCV does several times faster than an
    interleaved 4-channel one; box sums inside one channel's rows are unaffected by the stacking.

    Returns:
        (4 H + 1, W + 1) float64 integral image.
    """
    height, width = image.shape
    half = haar_px // 2
    kernel_x = np.ones((haar_px, haar_px), dtype=np.float32)
    kernel_x[:, :half] = -1.0
    kernel_y = np.ascontiguousarray(kernel_x.T)
    source = image.astype(np.float32)
    responses = np.empty((4, height, width), dtype=np.float32)
    cv2.filter2D(source, cv2.CV_32F, kernel_x, dst=responses[0], borderType=cv2.BORDER_REPLICATE)
    cv2.filter2D(source, cv2.CV_32F, kernel_y, dst=responses[1], borderType=cv2.BORDER_REPLICATE)
    np.abs(responses[:2], out=responses[2:])
    return cv2.integral(responses.reshape(4 * height, width), sdepth=cv2.CV_64F)


def describe(
    integrals: list[np.ndarray], uv_level: np.ndarray, level: np.ndarray, params: DescriptorParams
) -> np.ndarray:
    """Descriptors of features given in their level's pixels.

    Args:
        integrals: Per pyramid level, the output of :func:`haar_integral`.
        uv_level: (N, 2) feature positions in their level's pixels [px]; must lie at least
            ``params.margin_px`` from the border.
        level: (N,) pyramid level of each feature.
        params: Descriptor parameters.

    Returns:
        (N, 16) float32 unit descriptors (all-zero rows for perfectly flat windows).
    """
    count = len(uv_level)
    sums = np.empty((count, 36))
    step = params.subregion_px
    centre = np.rint(uv_level).astype(np.int64)
    for index, integral in enumerate(integrals):
        selected = np.flatnonzero(level == index)
        if selected.size == 0:
            continue
        height, width = (integral.shape[0] - 1) // 4, integral.shape[1] - 1
        # the 3 × 3 corners of the 2 × 2 sub-regions, clipped to the image, in all 4 channels
        cols = np.clip(centre[selected, 0], step, max(width - step, step))
        rows = np.clip(centre[selected, 1], step, max(height - step, step))
        base = (rows - step) * (width + 1) + (cols - step)
        corners = base[:, None] + _corner_offsets(height, width, step)
        sums[selected] = integral.reshape(-1)[corners]
    descriptors = sums @ _BOX_SUMS  # (N, 16): box sums from the 36 integral-image corners
    norm = np.sqrt(np.einsum("ij,ij->i", descriptors, descriptors))
    descriptors /= np.maximum(norm, 1e-12)[:, None]
    return descriptors.astype(np.float32)


def _box_sum_matrix() -> np.ndarray:
    """(36, 16) ±1 matrix from the integral image at the 3 × 3 × 4 corners (row, column,
    channel) to the 2 × 2 × 4 sub-region sums (row, column, channel), both row-major."""
    matrix = np.zeros((3, 3, 4, 2, 2, 4))
    for i in range(2):
        for j in range(2):
            for channel in range(4):
                matrix[i + 1, j + 1, channel, i, j, channel] = 1.0
                matrix[i, j, channel, i, j, channel] = 1.0
                matrix[i, j + 1, channel, i, j, channel] = -1.0
                matrix[i + 1, j, channel, i, j, channel] = -1.0
    return matrix.reshape(36, DESCRIPTOR_SIZE)


_BOX_SUMS = _box_sum_matrix()


def _corner_offsets(height: int, width: int, step: int) -> np.ndarray:
    """(36,) flat offsets of the 3 × 3 × 4 corners from the top-left one in a stacked integral."""
    stride = width + 1
    rows = np.arange(3)[:, None, None] * step * stride
    cols = np.arange(3)[None, :, None] * step
    channels = np.arange(4)[None, None, :] * height * stride
    return (rows + cols + channels).reshape(36)
