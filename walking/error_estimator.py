"""Latency-compensated error estimation: the controller's pose history and the estimator.

An estimate captured at tc and delivered later is compared with the controller's OWN left ankle
at tc (from a ring buffer of its past poses), giving world_M_odom_est = x̂(tc) · x_odom(tc)⁻¹;
a camera estimate is first moved to the left ankle with the controller's chain camera -> left
ankle at tc.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from sot.sensors import EstimateStatus, PoseEstimate
from walking.errors import ParameterError, WalkingError
from walking.se2 import se2_from_se3, se2_inverse


class StaleEstimateError(WalkingError, LookupError):
    """An estimate was captured before the oldest entry of the controller's history."""


class PoseHistory:
    """Ring buffer of the controller's odom left ankle (3, 3) and configuration, per tick.

    Args:
        capacity: Number of ticks kept.
        dt_s: Control period [s].
        nq: Configuration size (0 when the executor has none).
    """

    def __init__(self, capacity: int, dt_s: float, nq: int) -> None:
        self.capacity = int(capacity)
        self.dt_s = float(dt_s)
        self._left = np.zeros((self.capacity, 3, 3))
        self._q = np.zeros((self.capacity, nq))
        self._has_q = nq > 0
        self._newest = -1

    def push(self, index: int, odom_left_ankle: np.ndarray, q: np.ndarray | None) -> None:
        """Store tick ``index`` (ticks must be pushed in order)."""
        slot = index % self.capacity
        self._left[slot] = odom_left_ankle
        if self._has_q and q is not None:
            self._q[slot] = q
        self._newest = index

    def _slot(self, time_s: float) -> int:
        index = round(time_s / self.dt_s)
        if index > self._newest or index < 0:
            raise ParameterError(
                f"time {time_s:.4f} s is not in the controller history (newest tick "
                f"{self._newest}); estimates from the future are invalid"
            )
        if index <= self._newest - self.capacity:
            raise StaleEstimateError(
                f"estimate captured at {time_s:.4f} s is older than the history "
                f"({self.capacity * self.dt_s:.2f} s); raise ClosedLoopParameters.history_s"
            )
        return index % self.capacity

    def left_ankle_at(self, time_s: float) -> np.ndarray:
        """The controller's odom left ankle (3, 3) at a past tick time."""
        return self._left[self._slot(time_s)].copy()

    def q_at(self, time_s: float) -> np.ndarray:
        """The configuration (nq,) at a past tick time."""
        if not self._has_q:
            raise ParameterError("this executor has no joint configuration in its history")
        return self._q[self._slot(time_s)].copy()


class ErrorEstimator:
    """Turns pose estimates into world_M_odom estimates (latency-compensated).

    Estimates are gated before use: only the statuses in ``accepted_statuses`` are kept (by
    default map-based poses: visual odometry near a textureless wall drifts, and a LOST pose is
    never used), and an estimate whose position standard deviation (from its covariance)
    exceeds ``max_position_sigma_m`` is rejected. ``rejected`` counts the gated estimates.

    Args:
        history: The controller's history.
        robot: Robot whose kinematics give the chain camera -> left ankle (None: only
            "left_ankle" estimates are accepted).
        accepted_statuses: Estimate statuses used for correction.
        max_position_sigma_m: Largest accepted position standard deviation [m].
    """

    def __init__(
        self,
        history: PoseHistory,
        robot=None,
        accepted_statuses: frozenset[EstimateStatus] = frozenset(
            {EstimateStatus.TRACKING, EstimateStatus.RELOCALIZED}
        ),
        max_position_sigma_m: float = 0.05,
    ) -> None:
        self.history = history
        self.robot = robot
        self.accepted_statuses = frozenset(accepted_statuses)
        self.max_position_sigma_m = float(max_position_sigma_m)
        self.rejected = 0
        self._data = robot.model.createData() if robot is not None else None
        self._latest: PoseEstimate | None = None
        self.transform_odom_to_world: np.ndarray | None = None
        self.capture_time_s: float | None = None
        self.stale = 0

    def receive(self, estimates: list[PoseEstimate]) -> None:
        """Keep the newest accepted estimate (see the class docstring for the gates)."""
        for estimate in estimates:
            if not self.accepts(estimate):
                self.rejected += 1
                continue
            if self._latest is None or estimate.capture_time_s >= self._latest.capture_time_s:
                self._latest = estimate

    def accepts(self, estimate: PoseEstimate) -> bool:
        """Whether an estimate passes the status and covariance gates."""
        if not estimate.usable or estimate.status not in self.accepted_statuses:
            return False
        position_variance = np.diag(estimate.covariance)[:3]
        return bool(np.sqrt(position_variance.max()) <= self.max_position_sigma_m)

    def _left_ankle_world(self, estimate: PoseEstimate) -> np.ndarray:
        if estimate.frame == "left_ankle":
            return estimate.transform_frame_to_world
        if self.robot is None:
            raise ParameterError(
                f"estimate of frame {estimate.frame!r} from {estimate.source!r} needs the robot "
                "kinematics (camera -> left ankle); use the full-stack executor, or a plugin "
                "measuring 'left_ankle'"
            )
        frames = self.robot.frames
        names = {"camera": frames.left_camera, "left_camera": frames.left_camera}
        if estimate.frame not in names:
            raise ParameterError(
                f"unknown estimate frame {estimate.frame!r}; valid: 'left_ankle', 'camera'"
            )
        model = self.robot.model
        pin.framesForwardKinematics(model, self._data, self.history.q_at(estimate.capture_time_s))
        camera = self._data.oMf[model.getFrameId(names[estimate.frame])]
        ankle = self._data.oMf[model.getFrameId(frames.left_ankle)]
        camera_to_ankle = (camera.inverse() * ankle).homogeneous
        return estimate.transform_frame_to_world @ camera_to_ankle

    def measure(self, estimate: PoseEstimate) -> np.ndarray | None:
        """world_M_odom (3, 3) of one accepted estimate at its capture time, None otherwise."""
        if not self.accepts(estimate):
            return None
        try:
            odom_left = self.history.left_ankle_at(estimate.capture_time_s)
        except StaleEstimateError:
            self.stale += 1
            return None
        world_left = se2_from_se3(self._left_ankle_world(estimate))
        return world_left @ se2_inverse(odom_left)

    def update(self) -> bool:
        """Recompute world_M_odom_est from the newest estimate; True if it changed."""
        if self._latest is None:
            return False
        estimate, self._latest = self._latest, None
        transform = self.measure(estimate)
        if transform is None:
            return False
        self.transform_odom_to_world = transform
        self.capture_time_s = estimate.capture_time_s
        return True
