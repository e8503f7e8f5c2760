"""Putative matches between projected map points and image features, inside a search window.

Features are indexed by position in a k-d tree; each projected point queries its ``k`` nearest
features within ``radius_px`` and keeps the one of smallest descriptor distance, if below the
threshold and clearly better than the runner-up. A feature claimed by several points goes to the
closest descriptor. Everything is vectorized over points; descriptor distances are computed only
for the candidates inside the window.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from localization.errors import ParameterError


@dataclass(frozen=True)
class MatchParams:
    """Parameters of window matching.

    Attributes:
        search_radius_px: Window radius around the prediction of the first pass [px].
        refine_radius_px: Window radius around the first-pass pose of the second pass [px].
        max_descriptor_distance: Largest accepted Euclidean distance of unit descriptors [-].
        ratio: The best distance must be below ``ratio`` × the second best in the window [-].
        candidates: Nearest features examined per point [-].
        first_pass_points: Landmarks matched by tracking's first (wide-window) pass, an evenly
            strided subset of the predicted-visible ones, best ranked first; 0 matches all. The
            second pass always matches all of them [-].
    """

    search_radius_px: float = 30.0
    refine_radius_px: float = 4.0
    max_descriptor_distance: float = 0.45
    ratio: float = 0.9
    candidates: int = 8
    first_pass_points: int = 0

    def __post_init__(self) -> None:
        if self.search_radius_px <= 0 or self.refine_radius_px <= 0:
            raise ParameterError("search_radius_px and refine_radius_px must be > 0 [px]")
        if not 0 < self.max_descriptor_distance <= 2.0:
            raise ParameterError("max_descriptor_distance must be in (0, 2]")
        if not 0 < self.ratio <= 1.0 or self.candidates < 1:
            raise ParameterError("ratio must be in (0, 1] and candidates >= 1")
        if self.first_pass_points < 0:
            raise ParameterError(
                f"first_pass_points must be >= 0 (0: all), got {self.first_pass_points}"
            )


def match_in_window(
    projected_uv: np.ndarray,
    point_descriptors: np.ndarray,
    feature_tree: cKDTree,
    feature_descriptors: np.ndarray,
    radius_px: float,
    params: MatchParams,
) -> tuple[np.ndarray, np.ndarray]:
    """Match projected points to features.

    Args:
        projected_uv: (M, 2) predicted positions of the points [px].
        point_descriptors: (M, 16) descriptors of the points.
        feature_tree: k-d tree over the (N, 2) feature positions [px].
        feature_descriptors: (N, 16) descriptors of the features.
        radius_px: Search window radius [px].
        params: Thresholds.

    Returns:
        (point_index, feature_index): two (C,) int arrays of one-to-one matches.
    """
    count = feature_tree.n
    if count == 0 or len(projected_uv) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty.copy()
    k = min(params.candidates, count)
    _, neighbours = feature_tree.query(projected_uv, k=k, distance_upper_bound=radius_px)
    neighbours = neighbours.reshape(len(projected_uv), k)
    rows, slots = np.nonzero(neighbours < count)  # only candidates inside the window
    if rows.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty.copy()
    candidates = neighbours[rows, slots]
    similarity = np.einsum("pd,pd->p", feature_descriptors[candidates], point_descriptors[rows])
    distance = np.full(neighbours.shape, np.inf)
    distance[rows, slots] = np.sqrt(np.maximum(2.0 - 2.0 * similarity, 0.0))
    best_slot = np.argmin(distance, axis=1)
    point_rows = np.arange(len(distance))
    best = distance[point_rows, best_slot]
    if k > 1:
        distance[point_rows, best_slot] = np.inf
        second = distance.min(axis=1)
    else:
        second = np.full(len(distance), np.inf)
    accepted = (best <= params.max_descriptor_distance) & (best < params.ratio * second)
    point_index = np.flatnonzero(accepted)
    feature_index = neighbours[point_index, best_slot[point_index]]
    best = best[point_index]
    by_distance = np.argsort(best, kind="stable")
    _, first = np.unique(feature_index[by_distance], return_index=True)
    keep = by_distance[first]
    return point_index[keep], feature_index[keep]


def mutual_matches(
    descriptors_a: np.ndarray, descriptors_b: np.ndarray, ratio: float
) -> tuple[np.ndarray, np.ndarray]:
    """Mutual nearest neighbours of two unit-descriptor sets that pass Lowe's ratio test.

    Args:
        descriptors_a: (A, 16) unit descriptors.
        descriptors_b: (B, 16) unit descriptors.
        ratio: The best distance must be below ``ratio`` × the second best [-].

    Returns:
        (index_a, index_b): two (C,) int arrays of one-to-one matches.
    """
    similarity = descriptors_a @ descriptors_b.T
    if similarity.shape[1] < 2 or similarity.shape[0] < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    best_b = np.argmax(similarity, axis=1)
    best_a = np.argmax(similarity, axis=0)
    top2 = -np.partition(-similarity, 1, axis=1)[:, :2]
    distance = np.sqrt(np.maximum(2.0 - 2.0 * top2, 0.0))
    rows = np.arange(len(descriptors_a))
    good = (best_a[best_b] == rows) & (distance[:, 0] < ratio * distance[:, 1])
    return rows[good], best_b[good]
