"""The mapping run's map builders: keyframe choice, pose noise, the maps they build."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from localization.presets import indoor_slam_params
from sotnav.experiments.errors import ExperimentParameterError
from sotnav.experiments.map_builders import (
    MAP_BUILDERS,
    KnownPoseMapping,
    SlamMapping,
    builder_name,
)
from sotnav.experiments.mapping_run import MappingRunParameters, build_room_map, map_cache_key
from sotnav.experiments.paper import DemoParameters
from sotnav.world import load_world

SLAM_PARAMS = indoor_slam_params(keyframe_translation_m=0.15)


def _line_of_poses(steps_m: list[float], yaw_rad: float = 0.0) -> np.ndarray:
    """(N, 4, 4) camera poses along x at the given cumulated distances, yawing by yaw_rad each."""
    poses = []
    for index, x in enumerate(np.cumsum(steps_m)):
        pose = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, index * yaw_rad), np.array([x, 0.0, 1.4]))
        poses.append(pose.homogeneous)
    return np.array(poses)


def test_a_keyframe_is_made_by_enough_motion_or_enough_turn() -> None:
    poses = _line_of_poses([0.0, 0.05, 0.05, 0.05, 0.05, 0.2])  # x: 0, .05, .1, .15, .2, .4
    assert KnownPoseMapping().frames(poses, SLAM_PARAMS).tolist() == [0, 3, 5]
    turning = _line_of_poses([0.0] * 5, yaw_rad=0.04)  # in place, 0.04 rad per frame
    assert KnownPoseMapping().frames(turning, SLAM_PARAMS).tolist() == [0, 3]
    assert SlamMapping().frames(poses, SLAM_PARAMS).tolist() == list(range(6))


def test_exact_poses_are_kept_and_noisy_ones_are_seeded_and_sized() -> None:
    poses = _line_of_poses([0.1] * 400)
    np.testing.assert_array_equal(KnownPoseMapping().keyframe_poses(poses), poses)
    noisy = KnownPoseMapping(position_sigma_m=0.003, rotation_sigma_rad=0.002, seed=4)
    first, again = noisy.keyframe_poses(poses), noisy.keyframe_poses(poses)
    np.testing.assert_array_equal(first, again)
    assert not np.allclose(first, replace(noisy, seed=5).keyframe_poses(poses))
    twists = np.array(
        [pin.log6(pin.SE3(a).actInv(pin.SE3(b))).vector for a, b in zip(poses, first)]
    )
    np.testing.assert_allclose(twists[:, :3].std(axis=0), 0.003, rtol=0.2)
    np.testing.assert_allclose(twists[:, 3:].std(axis=0), 0.002, rtol=0.2)
    for pose in first:
        np.testing.assert_allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-12)


@pytest.mark.parametrize(
    ("field", "value"),
    [("position_sigma_m", -0.001), ("rotation_sigma_rad", float("nan")), ("seed", -1)],
)
def test_bad_noise_settings_are_refused(field: str, value: float) -> None:
    with pytest.raises(ExperimentParameterError, match=field):
        KnownPoseMapping(**{field: value})


def test_an_unknown_builder_is_refused_with_the_valid_names() -> None:
    with pytest.raises(ExperimentParameterError, match=r"KnownPoseMapping\(\), SlamMapping\(\)"):
        MappingRunParameters(builder="slam")  # type: ignore[arg-type]
    assert {builder_name(kind()) for kind in MAP_BUILDERS.values()} == set(MAP_BUILDERS)


def test_the_cache_key_follows_the_builder() -> None:
    world = load_world("paper_room")
    params = MappingRunParameters()
    keys = {
        map_cache_key(world, replace(params, builder=builder))
        for builder in (KnownPoseMapping(), SlamMapping(), KnownPoseMapping(0.001, 0.0, 0))
    }
    assert len(keys) == 3


def test_a_map_at_known_poses_has_its_keyframes_there_and_points_on_the_surfaces() -> None:
    params = DemoParameters.quick().mapping_run
    assert isinstance(params.builder, KnownPoseMapping)
    prior_map, error = build_room_map(load_world("paper_room"), params)
    assert error.builder == "known_poses" and error.registration_scale is None
    assert error.keyframe_position_max_m == 0.0  # exact poses: the walk's own
    assert error.num_keyframes == error.num_frames >= 2
    # the points lie on the rendered surfaces within the 320 px stereo's depth resolution
    # (about 5 cm at the 4 m of the far wall; a keyframe pose 10 cm off doubles it)
    assert error.point_depth_median_m < 0.08
    assert prior_map.num_points > 200


def test_a_slam_map_is_registered_onto_the_walk() -> None:
    params = replace(DemoParameters.quick().mapping_run, builder=SlamMapping())
    prior_map, error = build_room_map(load_world("paper_room"), params)
    assert error.builder == "slam" and error.num_frames > error.num_keyframes >= 2
    # the calibration error scales a SLAM map by a fraction of a percent; the similarity
    # takes it out, leaving SLAM's own drift over the 0.35 m walk
    assert abs(error.registration_scale - 1.0) < 0.02
    assert error.keyframe_position_max_m < 0.02
    assert prior_map.num_points > 200
