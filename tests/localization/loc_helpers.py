"""Helpers of the localization tests (imported by the test modules)."""

from __future__ import annotations

import cv2
import numpy as np


def textured_image(seed: int, shape: tuple[int, int] = (120, 160)) -> np.ndarray:
    """A random blob texture (uint8), smooth enough to have corners."""
    rng = np.random.default_rng(seed)
    noise = rng.uniform(0, 255, (shape[0] // 4, shape[1] // 4)).astype(np.float32)
    image = cv2.resize(noise, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC)
    return np.clip(image, 0, 255).astype(np.uint8)
