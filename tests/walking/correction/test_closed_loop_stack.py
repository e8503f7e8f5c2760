"""Full-stack execution in the loop and the adaptive cap's feasibility checks."""

from __future__ import annotations

import numpy as np

from sotnav.core.geometry import se2_from_se3, se2_from_xyyaw, se3_from_se2
from sotnav.simulation.drift import DriftModel
from sotnav.simulation.mocap import MotionCapturePlugin
from sotnav.simulation.simulation import kinematic_simulation
from walking.control.executors import StackExecutor
from walking.correction import apply_correction, schedule_correction
from walking.correction.feasibility import FeasibilityChecker, FeasibilityParameters
from walking.correction.working_references import WorkingReferences
from walking.whole_body.walking_stack import WalkingStack


def test_full_stack_closed_loop_with_camera_mocap(hrp2, short_walk):
    sim = kinematic_simulation(
        short_walk,
        StackExecutor(WalkingStack(hrp2)),
        drift=DriftModel(),
        seed=7,
        plugins=[MotionCapturePlugin("camera", seed=7)],
    )
    result = sim.run()
    assert result.failed_ticks == 0 and result.q is not None
    assert result.counters.configurations > 0 and len(result.corrections) >= 2
    assert np.all(np.isfinite(result.left_ankle_error_xyyaw))
    assert result.final_error_m < 0.05


def test_feasibility_accepts_small_and_rejects_huge_corrections(hrp2, short_walk):
    checker = FeasibilityChecker(hrp2, FeasibilityParameters(ik_ticks=40))
    for request, expected in (([0.0, 0.01, 0.0], True), ([0.0, -0.3, 0.0], False)):
        refs = WorkingReferences.from_trajectory(short_walk)
        windows = schedule_correction(refs, 0)
        left = se2_from_se3(refs.left_ankle[0])
        delta = left @ se2_from_xyyaw(np.array(request)) @ np.linalg.inv(left)
        apply_correction(refs, windows, delta)
        assert checker.feasible(refs, windows) is expected, checker.last_reason


def _gaze_angle_deg(robot, q: np.ndarray, world_m_odom: np.ndarray, point_world: np.ndarray):
    """Angle between the true left camera's optical axis and its bearing of ``point_world``."""
    import pinocchio as pin

    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    camera = data.oMf[robot.model.getFrameId(robot.frames.left_camera)].homogeneous
    world_m_camera = se3_from_se2(world_m_odom) @ camera
    bearing = point_world - world_m_camera[:3, 3]
    cosine = world_m_camera[:3, 2] @ bearing / np.linalg.norm(bearing)
    return float(np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0))))


def test_the_gaze_follows_the_belief_to_its_world_point(hrp2, short_walk):
    """With heading drift, the odom frame turns away from the world: a gaze held in odom looks
    beside its world point, one aimed by the controller's belief looks at it."""
    point = np.array([2.5, 0.3, 0.9])
    drift = DriftModel(bias_yaw_rad=0.012, sigma_xy_m=0.0, sigma_yaw_rad=0.0)
    runs = {
        "no drift": (DriftModel.none(), []),
        "open": (drift, []),
        "closed": (drift, [MotionCapturePlugin("camera", seed=3)]),
    }
    angles = {}
    for name, (model, plugins) in runs.items():
        sim = kinematic_simulation(
            short_walk,
            StackExecutor(WalkingStack(hrp2, gaze_point_world=point)),
            drift=model,
            seed=3,
            plugins=plugins,
        )
        result = sim.run()
        angles[name] = _gaze_angle_deg(
            hrp2, result.q[-1], result.transform_odom_to_world[-1], point
        )
    # the gaze shares its level with the upper-body posture: even without drift it lags a little
    assert angles["no drift"] < 2.0, angles
    assert angles["open"] > angles["no drift"] + 3.0, angles  # 7 landings turned odom by 4.8°
    assert angles["closed"] < angles["no drift"] + 0.3, angles


def test_aim_gaze_moves_the_target_into_the_believed_odom_frame(hrp2):
    point = np.array([2.0, -0.4, 1.1])
    stack = WalkingStack(hrp2, gaze_point_world=point)
    world_m_odom = se3_from_se2(se2_from_xyyaw(np.array([0.1, -0.05, 0.2])))
    stack.aim_gaze(world_m_odom)
    target_world = world_m_odom[:3, :3] @ stack.gaze.target_point_world + world_m_odom[:3, 3]
    np.testing.assert_allclose(target_world, point, atol=1e-12)
    np.testing.assert_array_equal(stack.gaze_point_world, point)  # the world point is kept
    WalkingStack(hrp2).aim_gaze(world_m_odom)  # no gaze: nothing to aim, no error
