"""Walking a pattern through the stack of tasks, in kinematic simulation at the control rate.

The stack is the one used on HRP-2 for walking (REFERENCE.md §1), with strict priorities:

0. the waist: height, roll and pitch (its yaw and xy are left to the legs);
1. both ankles, 6D, following the pattern's ankle trajectories with feed-forward velocities;
2. the centre of mass on the ground plane (xy), following the pattern's CoM;
3. the upper body (every joint outside the legs: torso, arms, hands, head) held, and the gaze
   (optional);
4. the posture (half-sitting) as the last, regularizing level;

with joint position and velocity limits as hard bounds. Each tick reads the references at the
tick's time, builds and solves the hierarchical QP, and integrates the configuration.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

import sot
from robots import Robot
from sot.hqp import SolveStatus
from sotnav.core.geometry import rotation_log_batch
from tasks import (
    CoMTask,
    FrameTask,
    GazeTask,
    JointPositionLimit,
    Kinematics,
    PostureTask,
    VelocityLimit,
)
from walking.errors import ParameterError


@dataclass(frozen=True)
class WalkingStackGains:
    """Gains [1/s] of the walking stack (HRP-2 used ≈175–200 for the walking tasks).

    Attributes:
        waist: Waist height/roll/pitch gain.
        ankles: Ankle tracking gain.
        com: CoM tracking gain.
        upper_body: Gain of the upper-body posture and the gaze.
        posture: Gain of the whole-body posture regularization.
    """

    waist: float = 175.0
    ankles: float = 175.0
    com: float = 175.0
    upper_body: float = 20.0
    posture: float = 5.0


@dataclass
class TrackingLog:
    """What a tracked walk produced, one row per control tick.

    Attributes:
        time_s: (N,) tick times [s].
        q: (N, nq) configurations.
        left_ankle_error_m: (N,) position error of the left ankle [m].
        right_ankle_error_m: (N,) position error of the right ankle [m].
        ankle_rotation_error_rad: (N,) largest ankle orientation error [rad].
        com_error_m: (N,) CoM ground-plane error [m].
        tick_s: (N,) wall time of each tick (kinematics + build + solve + integrate) [s].
        statuses: (N,) solver status names.
    """

    time_s: np.ndarray
    q: np.ndarray
    left_ankle_error_m: np.ndarray
    right_ankle_error_m: np.ndarray
    ankle_rotation_error_rad: np.ndarray
    com_error_m: np.ndarray
    tick_s: np.ndarray
    statuses: list[str] = field(default_factory=list)

    @property
    def max_ankle_error_m(self) -> float:
        """Largest ankle position error over the walk [m]."""
        return float(max(self.left_ankle_error_m.max(), self.right_ankle_error_m.max()))

    @property
    def com_rms_error_m(self) -> float:
        """RMS CoM ground-plane error over the walk [m]."""
        return float(np.sqrt(np.mean(self.com_error_m**2)))


def pose_velocity_world(transforms: np.ndarray, dt: float) -> np.ndarray:
    """World-aligned velocities (N, 6) (linear [m/s], angular [rad/s]) of poses (N, 4, 4).

    Central differences inside, one-sided at both ends.
    """
    if transforms.shape[0] < 2:
        return np.zeros((transforms.shape[0], 6))
    linear = np.gradient(transforms[:, :3, 3], dt, axis=0)
    rotations = transforms[:, :3, :3]
    ahead = np.concatenate([rotations[1:], rotations[-1:]])
    behind = np.concatenate([rotations[:1], rotations[:-1]])
    span = np.full(len(rotations), 2.0 * dt)
    span[0] = span[-1] = dt
    angular = rotation_log_batch(np.einsum("nij,nkj->nik", ahead, behind)) / span[:, None]
    return np.hstack([linear, angular])


def pose_velocity_at(transforms: np.ndarray, index: int, dt: float) -> np.ndarray:
    """Row ``index`` of :func:`pose_velocity_world` (6,), from the two neighbouring poses only.

    The same differences as :func:`pose_velocity_world` (central inside, one-sided at both
    ends) for one sample: a control tick needs one twist, not the whole window's.

    Args:
        transforms: (N, 4, 4) world_M_frame poses.
        index: Sample, 0 ≤ index < N.
        dt: Sampling period [s].
    """
    count = transforms.shape[0]
    if count < 2:
        return np.zeros(6)
    ahead, behind = min(index + 1, count - 1), max(index - 1, 0)
    span = (ahead - behind) * dt
    twist = np.empty(6)
    twist[:3] = (transforms[ahead, :3, 3] - transforms[behind, :3, 3]) / span
    relative = transforms[ahead, :3, :3] @ transforms[behind, :3, :3].T
    twist[3:] = pin.log3(relative) / span
    return twist


class WalkingStack:
    """The HRP-2 walking stack bound to one robot.

    Args:
        robot: A robot from :func:`robots.load_robot` (needs waist, ankles, and optionally a
            camera frame for the gaze); its upper-body joints
            (:attr:`robots.Robot.upper_body_joints`) are held by the upper-body posture.
        gains: Task gains.
        gaze_point_world: A world point (3,) [m] the left camera looks at, or None for no gaze.
            The stack works in the controller's odom frame: the gaze aims at the point where
            the controller believes it lies (:meth:`aim_gaze`; the world point itself while
            odom is the world).
        backend: HQP backend.
    """

    def __init__(
        self,
        robot: Robot,
        gains: WalkingStackGains | None = None,
        gaze_point_world: np.ndarray | None = None,
        backend: str = "auto",
    ) -> None:
        self.robot = robot
        self.gains = gains or WalkingStackGains()
        frames = robot.frames
        g = self.gains
        self.waist = FrameTask("waist", frames.waist, axes=("z", "roll", "pitch"), gain=g.waist)
        self.left_ankle = FrameTask("left_ankle", frames.left_ankle, gain=g.ankles)
        self.right_ankle = FrameTask("right_ankle", frames.right_ankle, gain=g.ankles)
        self.com = CoMTask("com", axes="xy", gain=g.com)
        self.upper_body = PostureTask(
            "upper_body", joints=list(robot.upper_body_joints), gain=g.upper_body
        )
        self.posture = PostureTask("posture", gain=g.posture)
        level_upper = [self.upper_body]
        self.gaze: GazeTask | None = None
        self.gaze_point_world: np.ndarray | None = None
        if gaze_point_world is not None and frames.left_camera is not None:
            self.gaze = GazeTask("gaze", frames.left_camera, gain=g.upper_body)
            self.gaze.set_target(gaze_point_world)
            self.gaze_point_world = self.gaze.target_point_world.copy()
            level_upper.insert(0, self.gaze)
        self.stack = sot.Stack(
            robot.model,
            levels=[
                [self.waist],
                [self.left_ankle, self.right_ankle],
                [self.com],
                level_upper,
                [self.posture],
            ],
            limits=[JointPositionLimit(), VelocityLimit()],
            backend=backend,
        )
        q_ref = robot.half_sitting()
        self.upper_body.set_target(q_ref)
        self.posture.set_target(q_ref)
        kinematics = Kinematics(robot.model)
        kinematics.update(q_ref)
        waist_id = robot.model.getFrameId(frames.waist)
        self.waist_height_m = float(kinematics.frame_placement(waist_id).translation[2])
        self.waist_to_com_x_m = float(
            kinematics.com[0] - kinematics.frame_placement(waist_id).translation[0]
        )

    def aim_gaze(self, transform_odom_to_world: np.ndarray) -> None:
        """Aim the gaze at its world point as located by the controller's belief.

        Args:
            transform_odom_to_world: (4, 4) believed world_M_odom; the gaze target becomes
                odom_M_world · gaze_point_world [m]. Without a gaze, nothing happens.
        """
        if self.gaze is None or self.gaze_point_world is None:
            return
        rotation = transform_odom_to_world[:3, :3]
        self.gaze.set_target(rotation.T @ (self.gaze_point_world - transform_odom_to_world[:3, 3]))

    def set_references(
        self,
        left_ankle: np.ndarray,
        right_ankle: np.ndarray,
        com_xy: np.ndarray,
        left_twist: np.ndarray | None = None,
        right_twist: np.ndarray | None = None,
        com_velocity_xy: np.ndarray | None = None,
    ) -> None:
        """Set this tick's references: ankle poses (4, 4), CoM (2,) and their velocities."""
        yaw = 0.5 * (
            np.arctan2(left_ankle[1, 0], left_ankle[0, 0])
            + np.arctan2(right_ankle[1, 0], right_ankle[0, 0])
        )
        waist = np.eye(4)
        waist[:3, :3] = pin.rpy.rpyToMatrix(0.0, 0.0, yaw)
        waist[2, 3] = self.waist_height_m
        self.waist.set_target(waist)
        self.left_ankle.set_target(left_ankle, left_twist)
        self.right_ankle.set_target(right_ankle, right_twist)
        self.com.set_target(com_xy, com_velocity_xy)

    def initial_configuration(self, left_ankle: np.ndarray, right_ankle: np.ndarray) -> np.ndarray:
        """Half-sitting placed on the given ankle poses (4, 4): base under the feet' middle."""
        q = self.robot.half_sitting()
        mid = 0.5 * (left_ankle[:3, 3] + right_ankle[:3, 3])
        yaw = 0.5 * (
            np.arctan2(left_ankle[1, 0], left_ankle[0, 0])
            + np.arctan2(right_ankle[1, 0], right_ankle[0, 0])
        )
        kinematics = Kinematics(self.robot.model)
        kinematics.update(q)
        model = self.robot.model
        lf = kinematics.frame_placement(model.getFrameId(self.robot.frames.left_ankle))
        rf = kinematics.frame_placement(model.getFrameId(self.robot.frames.right_ankle))
        feet_mid_in_base = 0.5 * (lf.translation + rf.translation) - q[:3]
        rotation = pin.rpy.rpyToMatrix(0.0, 0.0, yaw)
        q[:3] = mid - rotation @ feet_mid_in_base
        q[3:7] = pin.Quaternion(rotation).coeffs()
        return q

    def settle(self, q: np.ndarray, dt: float, ticks: int = 400, tolerance_m: float = 1e-7):
        """Run the stack on fixed references until the errors fall below ``tolerance_m``."""
        for _ in range(ticks):
            v = self.stack.solve(q, dt)
            q = self.stack.integrate(q, v, dt)
            errors = self.stack.last.problem.errors
            worst = max(float(np.abs(errors[name]).max()) for name in errors if name != "posture")
            if worst < tolerance_m:
                break
        return q

    def track(
        self,
        trajectory,
        q0: np.ndarray | None = None,
        settle: bool = True,
        on_tick: Callable[[int, int], None] | None = None,
    ) -> TrackingLog:
        """Walk a :class:`~walking.pattern.trajectory.WalkingTrajectory` tick by tick.

        Args:
            trajectory: The pattern (its dt is the control period).
            q0: Initial configuration (nq,); default: half-sitting on the first ankle poses.
            settle: Converge onto the first sample's references before walking.
            on_tick: Called with (ticks done, ticks in all) after each tick (progress bars).

        Returns:
            The per-tick log.
        """
        times = np.asarray(trajectory.time_s)
        if times.size < 2:
            raise ParameterError("trajectory must hold at least two samples")
        dt = float(times[1] - times[0])
        left, right = np.asarray(trajectory.left_ankle), np.asarray(trajectory.right_ankle)
        com = np.asarray(trajectory.com_m)
        com_velocity = np.asarray(trajectory.com_velocity_m_s)
        left_twist = pose_velocity_world(left, dt)
        right_twist = pose_velocity_world(right, dt)
        q = self.initial_configuration(left[0], right[0]) if q0 is None else np.array(q0)
        if settle:
            self.set_references(left[0], right[0], com[0, :2])
            q = self.settle(q, dt)
        model = self.robot.model
        nq, n = model.nq, times.size
        log = TrackingLog(
            time_s=times,
            q=np.zeros((n, nq)),
            left_ankle_error_m=np.zeros(n),
            right_ankle_error_m=np.zeros(n),
            ankle_rotation_error_rad=np.zeros(n),
            com_error_m=np.zeros(n),
            tick_s=np.zeros(n),
        )
        for k in range(n):
            # errors of the configuration reached at this tick's time
            log.q[k] = q
            start = time.perf_counter()
            self.set_references(
                left[k], right[k], com[k, :2], left_twist[k], right_twist[k], com_velocity[k, :2]
            )
            problem = self.stack.build(q, dt)
            solution = self.stack.solve_problem(problem)
            q = self.stack.integrate(q, solution.v, dt)
            log.tick_s[k] = time.perf_counter() - start
            errors = problem.errors
            log.left_ankle_error_m[k] = np.linalg.norm(errors["left_ankle"][:3])
            log.right_ankle_error_m[k] = np.linalg.norm(errors["right_ankle"][:3])
            log.ankle_rotation_error_rad[k] = max(
                np.linalg.norm(errors["left_ankle"][3:]), np.linalg.norm(errors["right_ankle"][3:])
            )
            log.com_error_m[k] = np.linalg.norm(errors["com"])
            log.statuses.append(solution.status.name)
            if on_tick is not None:
                on_tick(k + 1, n)
        if any(status == SolveStatus.FAILED.name for status in log.statuses):
            failed = log.statuses.count(SolveStatus.FAILED.name)
            raise RuntimeError(f"the stack failed on {failed} of {n} ticks while walking")
        return log
