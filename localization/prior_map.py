"""The prior map: 3D points with descriptors, and keyframes with poses and observations.

Observations are stored per keyframe in compressed-row form: the observations of keyframe k are
rows ``keyframe_offsets[k]:keyframe_offsets[k + 1]`` of ``observation_point`` (map point index),
``observation_uv`` (left-image position) and ``observation_descriptor``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from localization.camera import RectifiedStereo
from localization.descriptor import DESCRIPTOR_SIZE
from localization.errors import MapError


def _check(array: np.ndarray, name: str, shape: tuple[int | None, ...], dtype: type) -> np.ndarray:
    array = np.asarray(array)
    if array.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(array.shape, shape, strict=True)
    ):
        raise MapError(f"map field {name} has shape {array.shape}, expected {shape}")
    if np.issubdtype(array.dtype, np.floating) and not np.all(np.isfinite(array)):
        raise MapError(f"map field {name} holds non-finite values")
    return np.ascontiguousarray(array, dtype=dtype)


@dataclass(frozen=True, eq=False)
class PriorMap:
    """A prior map of the environment (immutable once built).

    Attributes:
        stereo: Rectified stereo rig the map was built with (localization must match it).
        points_world: (P, 3) map points in the world frame [m].
        point_descriptors: (P, 16) float32 unit descriptors of the points.
        keyframe_poses: (K, 4, 4) ``world_M_camera`` of the keyframes [m].
        keyframe_ids: (K,) frame numbers of the keyframes in their sequence.
        keyframe_offsets: (K + 1,) int64 row offsets of each keyframe's observations.
        observation_point: (O,) int64 index of the observed map point.
        observation_uv: (O, 2) left-image position of the observation [px].
        observation_descriptor: (O, 16) float32 descriptor of the observation.
    """

    stereo: RectifiedStereo
    points_world: np.ndarray
    point_descriptors: np.ndarray
    keyframe_poses: np.ndarray
    keyframe_ids: np.ndarray
    keyframe_offsets: np.ndarray
    observation_point: np.ndarray
    observation_uv: np.ndarray
    observation_descriptor: np.ndarray

    def __post_init__(self) -> None:
        points = _check(self.points_world, "points_world", (None, 3), np.float64)
        count = len(points)
        descriptors = _check(
            self.point_descriptors, "point_descriptors", (count, DESCRIPTOR_SIZE), np.float32
        )
        poses = _check(self.keyframe_poses, "keyframe_poses", (None, 4, 4), np.float64)
        keyframes = len(poses)
        ids = _check(self.keyframe_ids, "keyframe_ids", (keyframes,), np.int64)
        offsets = _check(self.keyframe_offsets, "keyframe_offsets", (keyframes + 1,), np.int64)
        observed = _check(self.observation_point, "observation_point", (None,), np.int64)
        total = len(observed)
        uv = _check(self.observation_uv, "observation_uv", (total, 2), np.float64)
        obs_desc = _check(
            self.observation_descriptor,
            "observation_descriptor",
            (total, DESCRIPTOR_SIZE),
            np.float32,
        )
        if offsets[0] != 0 or offsets[-1] != total or np.any(np.diff(offsets) < 0):
            raise MapError("keyframe_offsets must start at 0, be non-decreasing, end at O")
        if total and (observed.min() < 0 or observed.max() >= count):
            raise MapError(f"observation_point indices must lie in 0..{count - 1}")
        rotations = poses[:, :3, :3]
        orthogonal = np.abs(rotations @ np.swapaxes(rotations, 1, 2) - np.eye(3)).max(initial=0.0)
        if orthogonal > 1e-6:
            raise MapError(f"keyframe rotations are not orthonormal (error {orthogonal:.2e})")
        for name, value in (
            ("points_world", points),
            ("point_descriptors", descriptors),
            ("keyframe_poses", poses),
            ("keyframe_ids", ids),
            ("keyframe_offsets", offsets),
            ("observation_point", observed),
            ("observation_uv", uv),
            ("observation_descriptor", obs_desc),
        ):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def num_points(self) -> int:
        """Number of map points P."""
        return len(self.points_world)

    @property
    def num_keyframes(self) -> int:
        """Number of keyframes K."""
        return len(self.keyframe_poses)

    @property
    def is_empty(self) -> bool:
        """Whether the map has no point or no keyframe (it cannot localize anything)."""
        return self.num_points == 0 or self.num_keyframes == 0

    def observations(self, keyframe: int) -> slice:
        """Rows of the observations of one keyframe."""
        return slice(int(self.keyframe_offsets[keyframe]), int(self.keyframe_offsets[keyframe + 1]))
