"""The closed control loop of the paper, in kinematic simulation.

Per control tick (200 Hz by default), in this order:

1. the executor reaches the tick's references (walking.executors);
2. at a foot landing the true world_M_odom slips (walking.drift);
3. the controller stores its own left-ankle pose (and q) in a history ring buffer;
4. the sensor bus streams the configuration (~75 Hz), runs each plugin at its own rate and
   delivers estimates once their latency has elapsed (walking.sensor_bus);
5. the error estimator (10 Hz) turns the newest usable estimate into world_M_odom_est =
   x̂(tc) · x_odom(tc)⁻¹ with the controller's pose at the CAPTURE time tc (latency
   compensation); a camera estimate is first moved to the left ankle with the controller's own
   chain camera→left ankle at tc;
6. at a double support, when no correction is running (t >= t2 of the previous one), the
   correction layer rewrites the future references (walking.correction).

The true pose of any body is world_M_odom · (its odom pose); errors are measured on the left
ankle in x, y (and yaw) against the ORIGINAL plan.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from sot.sensors import ConfigurationMessage, PoseEstimate, SensorPlugin
from walking.correction import (
    CorrectionParameters,
    CorrectionWindows,
    apply_correction,
    cap_correction,
    odom_correction,
    schedule_correction,
)
from walking.drift import DriftModel
from walking.errors import ParameterError, WalkingError
from walking.executors import ReferenceExecutor, StackExecutor
from walking.preview_control import compute_preview_gains
from walking.se2 import se2_from_se3, se2_inverse, se3_from_se2, xyyaw_from_se2
from walking.sensor_bus import BusCounters, RateTimer, SensorBus
from walking.trajectory import WalkingTrajectory
from walking.working_references import WorkingReferences

#: (references, windows, uncapped Δ_odom (3, 3), odom left ankle (3, 3), q or None) ->
#: (capped Δ_odom (3, 3), requested δ_local (3,)).
CapPolicy = Callable[
    [WorkingReferences, CorrectionWindows, np.ndarray, np.ndarray, "np.ndarray | None"],
    tuple[np.ndarray, np.ndarray],
]


class StaleEstimateError(WalkingError, LookupError):
    """An estimate was captured before the oldest entry of the controller's history."""


@dataclass(frozen=True)
class ClosedLoopParameters:
    """Rates and switches of the loop (the control period is the pattern's dt).

    Attributes:
        configuration_rate_hz: Configuration stream to the plugins [Hz] (paper: ~75).
        estimator_rate_hz: Error estimation rate [Hz] (paper: 10).
        history_s: Length of the controller's pose history for latency compensation [s].
        correct: Whether the correction layer rewrites the references (False: open loop).
        correction: Cap and CoM mode of the correction layer.
    """

    configuration_rate_hz: float = 75.0
    estimator_rate_hz: float = 10.0
    history_s: float = 2.0
    correct: bool = True
    correction: CorrectionParameters = field(default_factory=CorrectionParameters)

    def __post_init__(self) -> None:
        for name in ("configuration_rate_hz", "estimator_rate_hz", "history_s"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ParameterError(f"ClosedLoopParameters.{name}={value!r} must be finite > 0")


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

    Args:
        history: The controller's history.
        robot: Robot whose kinematics give the chain camera -> left ankle (None: only
            "left_ankle" estimates are accepted).
    """

    def __init__(self, history: PoseHistory, robot=None) -> None:
        self.history = history
        self.robot = robot
        self._data = robot.model.createData() if robot is not None else None
        self._latest: PoseEstimate | None = None
        self.transform_odom_to_world: np.ndarray | None = None
        self.capture_time_s: float | None = None
        self.stale = 0

    def receive(self, estimates: list[PoseEstimate]) -> None:
        """Keep the usable estimate with the newest capture time."""
        for estimate in estimates:
            if not estimate.usable:
                continue
            if self._latest is None or estimate.capture_time_s >= self._latest.capture_time_s:
                self._latest = estimate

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

    def update(self) -> bool:
        """Recompute world_M_odom_est from the newest estimate; True if it changed."""
        if self._latest is None:
            return False
        estimate, self._latest = self._latest, None
        try:
            odom_left = self.history.left_ankle_at(estimate.capture_time_s)
        except StaleEstimateError:
            self.stale += 1
            return False
        world_left = se2_from_se3(self._left_ankle_world(estimate))
        self.transform_odom_to_world = world_left @ se2_inverse(odom_left)
        self.capture_time_s = estimate.capture_time_s
        return True


@dataclass(frozen=True)
class CorrectionRecord:
    """One applied correction.

    Attributes:
        time_s: When it was computed [s].
        capture_time_s: Capture time of the estimate it used [s].
        requested_xyyaw: (3,) uncapped δ in the left ankle frame (x [m], y [m], yaw [rad]).
        applied_xyyaw: (3,) capped δ in the left ankle frame.
        t1_s: End of the first swing [s].
        t2_s: End of the second swing [s].
    """

    time_s: float
    capture_time_s: float
    requested_xyyaw: np.ndarray
    applied_xyyaw: np.ndarray
    t1_s: float
    t2_s: float


@dataclass
class ClosedLoopResult:
    """What a closed-loop (or open-loop) walk produced.

    Attributes:
        time_s: (N,) tick times [s].
        left_ankle_error_xyyaw: (N, 3) true left ankle minus plan, in the plan's left ankle frame
            (x [m], y [m], yaw [rad]).
        transform_odom_to_world: (N, 3, 3) true world_M_odom per tick.
        references: The working references after all corrections.
        corrections: The applied corrections.
        counters: Sensor-bus counters.
        stale_estimates: Estimates older than the history (ignored).
        q: (N, nq) configurations (full-stack executor) or None.
        failed_ticks: Ticks where the stack failed (full-stack executor).
    """

    time_s: np.ndarray
    left_ankle_error_xyyaw: np.ndarray
    transform_odom_to_world: np.ndarray
    references: WorkingReferences
    corrections: list[CorrectionRecord]
    counters: BusCounters
    stale_estimates: int
    q: np.ndarray | None
    failed_ticks: int = 0

    @property
    def left_ankle_error_m(self) -> np.ndarray:
        """(N,) x-y distance of the true left ankle from the plan [m]."""
        return np.linalg.norm(self.left_ankle_error_xyyaw[:, :2], axis=1)

    @property
    def final_error_m(self) -> float:
        """Left ankle x-y error at the end of the walk [m]."""
        return float(self.left_ankle_error_m[-1])


def fixed_cap_policy(cap_xyyaw: np.ndarray) -> CapPolicy:
    """The paper's fixed per-axis cap (see walking.correction.cap_correction)."""
    caps = np.asarray(cap_xyyaw, dtype=float)

    def policy(references, windows, delta_odom, odom_left, q):
        return cap_correction(delta_odom, odom_left, caps)

    return policy


class ClosedLoopSimulation:
    """Walks a pattern with drift, sensor plugins and the correction layer.

    Args:
        trajectory: The planned walk (world frame = initial odom frame).
        executor: Reference-level or full-stack executor.
        drift: Execution-error model.
        parameters: Loop rates and correction settings.
        seed: Seed of the drift draws.
        cap_policy: How a requested correction is capped (default: the fixed per-axis cap of
            ``parameters.correction``; see walking.feasibility for the adaptive one).
        initial_transform_odom_to_world: (3, 3) SE(2) initial world_M_odom (default identity),
            e.g. to start the robot off its planned start.
    """

    def __init__(
        self,
        trajectory: WalkingTrajectory,
        executor: ReferenceExecutor | StackExecutor | None = None,
        drift: DriftModel | None = None,
        parameters: ClosedLoopParameters | None = None,
        seed: int = 0,
        cap_policy: CapPolicy | None = None,
        initial_transform_odom_to_world: np.ndarray | None = None,
    ) -> None:
        self.trajectory = trajectory
        self.executor = executor or ReferenceExecutor()
        self.drift = drift or DriftModel()
        self.parameters = parameters or ClosedLoopParameters()
        self.rng = np.random.default_rng(seed)
        self.cap_policy = cap_policy or fixed_cap_policy(self.parameters.correction.cap_xyyaw)
        self.references = WorkingReferences.from_trajectory(trajectory)
        self.plugins: list[SensorPlugin] = []
        initial = (
            np.eye(3)
            if initial_transform_odom_to_world is None
            else initial_transform_odom_to_world
        )
        self._world_M_odom = np.array(initial, dtype=float)
        self._state = None
        self._time_s = -1.0
        self._plan_left = se2_from_se3(trajectory.left_ankle)

    def attach(self, plugin: SensorPlugin) -> None:
        """Attach a sensor plugin (before :meth:`run`)."""
        self.plugins.append(plugin)

    def true_transform(self, frame: str, time_s: float) -> np.ndarray:
        """True world_M_frame (4, 4) of "left_ankle" or "camera" at the CURRENT tick time.

        Raises:
            ParameterError: Not at the current tick, unknown frame, or no configuration for the
                camera with the reference-level executor.
        """
        if self._state is None or abs(time_s - self._time_s) > 1e-9:
            raise ParameterError(
                f"the truth is only available at the current tick {self._time_s:.4f} s, asked "
                f"for {time_s:.4f} s"
            )
        world = se3_from_se2(self._world_M_odom)
        if frame == "left_ankle":
            return world @ self._state.left_ankle
        if frame == "camera":
            robot = self.executor.robot
            if robot is None or self._state.q is None:
                raise ParameterError(
                    "the camera pose needs a joint configuration: use the full-stack executor"
                )
            data = robot.model.createData()
            pin.framesForwardKinematics(robot.model, data, self._state.q)
            camera = data.oMf[robot.model.getFrameId(robot.frames.left_camera)].homogeneous
            return world @ camera
        raise ParameterError(f"unknown frame {frame!r}; valid: 'left_ankle', 'camera'")

    def run(self) -> ClosedLoopResult:
        """Walk the whole pattern; returns the logs."""
        refs = self.references
        params = self.parameters
        n, dt = refs.n_samples, refs.dt_s
        robot = self.executor.robot
        nq = robot.model.nq if robot is not None else 0
        history = PoseHistory(max(2, round(params.history_s / dt)), dt, nq)
        estimator = ErrorEstimator(history, robot)
        bus = SensorBus(self.plugins, params.configuration_rate_hz)
        estimator_timer = RateTimer(params.estimator_rate_hz, "error estimator")
        gains = None
        if params.correction.com_mode == "lipm":
            gains = compute_preview_gains(self.trajectory.parameters)
        landing_side = {int(k): refs.sides[j + 2] for j, k in enumerate(refs.swing_end_index)}
        errors = np.zeros((n, 3))
        world_log = np.zeros((n, 3, 3))
        q_log = np.zeros((n, nq)) if nq else None
        corrections: list[CorrectionRecord] = []
        next_allowed = 0
        self.executor.start(refs)
        for k in range(n):
            time_s = float(k * dt)
            state = self.executor.step(refs, k)
            self._state, self._time_s = state, time_s
            if k in landing_side:
                foot = state.left_ankle if landing_side[k] == "left" else state.right_ankle
                self._world_M_odom = self.drift.land(
                    self._world_M_odom, se2_from_se3(foot), self.rng
                )
            odom_left = se2_from_se3(state.left_ankle)
            true_left = self._world_M_odom @ odom_left
            errors[k] = xyyaw_from_se2(se2_inverse(self._plan_left[k]) @ true_left)
            world_log[k] = self._world_M_odom
            if q_log is not None:
                q_log[k] = state.q
            history.push(k, odom_left, state.q)
            message = None if state.q is None else ConfigurationMessage(time_s, state.q.copy())
            estimator.receive(bus.step(time_s, message))
            if estimator_timer.due(time_s):
                estimator.update()
            if not params.correct or k < next_allowed or estimator.transform_odom_to_world is None:
                continue
            windows = schedule_correction(refs, k)
            if windows is None:
                continue
            reference_left = se2_from_se3(refs.left_ankle[k])
            delta = odom_correction(
                estimator.transform_odom_to_world, self._plan_left[k], reference_left
            )
            capped, requested = self.cap_policy(refs, windows, delta, reference_left, state.q)
            apply_correction(refs, windows, capped, params.correction.com_mode, gains)
            applied = xyyaw_from_se2(se2_inverse(reference_left) @ capped @ reference_left)
            corrections.append(
                CorrectionRecord(
                    time_s,
                    float(estimator.capture_time_s),
                    requested,
                    applied,
                    windows.t1_index * dt,
                    windows.t2_index * dt,
                )
            )
            next_allowed = windows.t2_index
        return ClosedLoopResult(
            time_s=np.asarray(self.trajectory.time_s),
            left_ankle_error_xyyaw=errors,
            transform_odom_to_world=world_log,
            references=refs,
            corrections=corrections,
            counters=bus.counters,
            stale_estimates=estimator.stale,
            q=q_log,
            failed_ticks=getattr(self.executor, "failed_ticks", 0),
        )
