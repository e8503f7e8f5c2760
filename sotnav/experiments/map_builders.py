"""How the mapping run turns its stereo pairs into the prior map: two strategies.

The mapping walk is drift-free (its odom frame is the world), so the walk's kinematics give the
true pose of every stereo pair it captures. A builder gets those poses and a way to capture the
(rectified) pair of any frame, and returns the map in the world frame:

* :class:`KnownPoseMapping` (the default): keyframes picked by the cameras' motion, their
  points triangulated at the walk's camera poses (optionally perturbed by a motion capture's
  noise) and refined (:func:`localization.mapping.build_map_from_poses`). Points triangulated
  with the believed calibration at the true poses are where the localizer, which uses the same
  calibration, expects them from those poses: near the mapping walk a calibration error does
  not bias the estimates.
* :class:`SlamMapping` (the paper's): stereo visual SLAM with local bundle adjustment over
  every frame, without poses (:func:`localization.slam.build_map_by_slam`), then registered
  onto the walk by the similarity of :mod:`sotnav.experiments.map_registration`. A calibration
  error distorts a SLAM map non-rigidly (about 2 cm over the 2 m walk with the default
  calibration draw), which no similarity removes and which biases every estimate against it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import pinocchio as pin

from localization.camera import RectifiedStereo
from localization.mapping import build_map_from_poses
from localization.prior_map import PriorMap
from localization.slam import SlamParameters, build_map_by_slam
from sotnav.core.validation import check_fields
from sotnav.experiments.errors import ExperimentParameterError
from sotnav.experiments.map_registration import fit_similarity, register_map

#: Captures the rectified stereo pair of one frame of the walk: frame index -> (left, right).
CapturePair = Callable[[int], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class BuiltMap:
    """A builder's output.

    Attributes:
        prior_map: The map in the world frame.
        frame_ids: (F,) indices of the frames the builder used.
        frame_poses: (F, 4, 4) world_M_camera it gave those frames (estimated or given).
        registration_scale: Scale of the similarity that put the map in the world [-] (None
            when the map was built in the world frame).
    """

    prior_map: PriorMap
    frame_ids: np.ndarray
    frame_poses: np.ndarray
    registration_scale: float | None


class MapBuilder(Protocol):
    """Builds the prior map from the mapping walk's frames."""

    def frames(self, camera_poses: np.ndarray, params: SlamParameters) -> np.ndarray:
        """(F,) indices of the frames to capture, from the (N, 4, 4) left camera poses."""

    def build(
        self,
        camera_poses: np.ndarray,
        frames: np.ndarray,
        capture: CapturePair,
        stereo: RectifiedStereo,
        params: SlamParameters,
        progress: Callable[[int], None] | None = None,
    ) -> BuiltMap:
        """The map from ``frames``, the (F,) indices :meth:`frames` picked (``progress`` gets
        each frame id)."""


def _pairs(
    frames: np.ndarray, capture: CapturePair
) -> Iterator[tuple[int, np.ndarray, np.ndarray]]:
    for index in frames:
        left, right = capture(int(index))
        yield int(index), left, right


@dataclass(frozen=True)
class SlamMapping:
    """Stereo visual SLAM over every frame, then a similarity onto the walk (the paper's map)."""

    def frames(self, camera_poses: np.ndarray, params: SlamParameters) -> np.ndarray:
        """Every frame of the walk."""
        return np.arange(len(camera_poses))

    def build(
        self,
        camera_poses: np.ndarray,
        frames: np.ndarray,
        capture: CapturePair,
        stereo: RectifiedStereo,
        params: SlamParameters,
        progress: Callable[[int], None] | None = None,
    ) -> BuiltMap:
        """SLAM from the first camera pose, registered onto the walk's camera poses."""
        result = build_map_by_slam(
            _pairs(frames, capture), stereo, params, camera_poses[frames[0]], progress
        )
        to_world = fit_similarity(result.poses, camera_poses[result.frame_ids])
        return BuiltMap(
            register_map(result.prior_map, to_world),
            result.frame_ids,
            to_world.apply_poses(result.poses),
            to_world.scale,
        )


@dataclass(frozen=True)
class KnownPoseMapping:
    """Keyframes at the walk's camera poses, as a motion capture of the mapping run gives them.

    A frame is a keyframe when the left camera moved by ``params.keyframe_translation_m`` or
    turned by ``params.keyframe_rotation_rad`` from the previous keyframe (the first frame is
    one).

    Attributes:
        position_sigma_m: Standard deviation of the noise added to each keyframe's position,
            per axis [m] (0: the walk's exact poses).
        rotation_sigma_rad: Standard deviation of the noise added to each keyframe's
            orientation, per axis [rad].
        seed: Seed of that noise.
    """

    position_sigma_m: float = 0.0
    rotation_sigma_rad: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        check_fields(self, ("position_sigma_m",), low=0.0, unit="m", error=ExperimentParameterError)
        check_fields(
            self, ("rotation_sigma_rad",), low=0.0, unit="rad", error=ExperimentParameterError
        )
        check_fields(self, ("seed",), low=0, integer=True, error=ExperimentParameterError)

    def frames(self, camera_poses: np.ndarray, params: SlamParameters) -> np.ndarray:
        """The keyframes: the first frame, then each motion past the keyframe thresholds."""
        keys = [0]
        for index in range(1, len(camera_poses)):
            motion = pin.SE3(camera_poses[keys[-1]]).actInv(pin.SE3(camera_poses[index]))
            moved = np.linalg.norm(motion.translation) >= params.keyframe_translation_m
            turned = np.linalg.norm(pin.log3(motion.rotation)) >= params.keyframe_rotation_rad
            if moved or turned:
                keys.append(index)
        return np.array(keys, dtype=int)

    def keyframe_poses(self, camera_poses: np.ndarray) -> np.ndarray:
        """(K, 4, 4) the given poses, each moved by a seeded random twist of the set sigmas."""
        poses = np.array(camera_poses, dtype=float, copy=True)
        if self.position_sigma_m == 0.0 and self.rotation_sigma_rad == 0.0:
            return poses
        rng = np.random.default_rng(self.seed)
        sigma = np.array([self.position_sigma_m] * 3 + [self.rotation_sigma_rad] * 3)
        for k, pose in enumerate(poses):
            noise = pin.exp6(pin.Motion(sigma * rng.standard_normal(6)))
            poses[k] = (pin.SE3(pose) * noise).homogeneous
        return poses

    def build(
        self,
        camera_poses: np.ndarray,
        frames: np.ndarray,
        capture: CapturePair,
        stereo: RectifiedStereo,
        params: SlamParameters,
        progress: Callable[[int], None] | None = None,
    ) -> BuiltMap:
        """Triangulate the keyframes at their (noisy) known poses and refine the points."""
        poses = self.keyframe_poses(camera_poses[frames])
        keyframes = (
            (frame_id, left, right, pose)
            for (frame_id, left, right), pose in zip(_pairs(frames, capture), poses, strict=True)
        )
        prior_map = build_map_from_poses(keyframes, stereo, params.mapping, progress)
        return BuiltMap(prior_map, frames, poses, None)


#: Builders by the name the CLI and the metrics use.
MAP_BUILDERS: dict[str, type] = {"known_poses": KnownPoseMapping, "slam": SlamMapping}


def builder_name(builder: MapBuilder) -> str:
    """The name of ``builder`` in :data:`MAP_BUILDERS`.

    Raises:
        ExperimentParameterError: If it is not one of them.
    """
    for name, kind in MAP_BUILDERS.items():
        if type(builder) is kind:
            return name
    kinds = ", ".join(f"{kind.__name__}()" for kind in MAP_BUILDERS.values())
    raise ExperimentParameterError(
        f"map builder {builder!r} is not a builder object; pass one of {kinds} (by name: "
        f"MAP_BUILDERS[name]() with a name in {sorted(MAP_BUILDERS)})"
    )
