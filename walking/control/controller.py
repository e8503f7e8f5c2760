"""The walking controller: references, body motion, belief of world_M_odom, corrections.

The controller lives in its odometry frame. At each control tick it

1. moves its body along the tick's references (:meth:`Controller.act`: the reference-level or
   the full-stack executor of :mod:`walking.control.executors`) and says which foot lands;
2. remembers its own left-ankle pose and configuration (latency compensation, :meth:`remember`);
3. streams its configuration to the sensors when asked (:meth:`configuration`);
4. takes the estimates delivered to it (:meth:`receive`) into its estimation strategy;
5. when its correction scheme schedules one, rewrites the future references (:meth:`correct`).

It never reads the truth: a :class:`~sotnav.simulation.simulation.Simulation` (or a real robot's
middleware) delivers the estimates, and the plant executes what :meth:`act` returns. The walk
is a sequence of :class:`Segment`: the planned pattern, then the settle steps of a scheme that
has them (:meth:`next_segment`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from sotnav.core.geometry import se2_from_se3, se2_inverse, se3_from_se2, xyyaw_from_se2
from sotnav.core.sensors import ConfigurationMessage, PoseEstimate, Proprioception
from walking.control.estimation import EstimateGates, Estimation, EstimationCounters, OdomBelief
from walking.control.executors import ReferenceExecutor, StackExecutor
from walking.control.scheme import CorrectionScheme, DriftAwareScheme
from walking.control.segment import BodyCommand, Segment
from walking.control.settle import FinalSettle
from walking.control.stabilizer import FlexibilityStabilizer
from walking.correction.blend import apply_correction, cap_correction, odom_correction
from walking.correction.history import PoseHistory
from walking.correction.settle import SettleStep
from walking.correction.windows import CorrectionWindows
from walking.correction.working_references import WorkingReferences
from walking.correction.zmp_guard import keep_zmp_inside
from walking.errors import ParameterError
from walking.pattern.preview_control import PreviewGains, compute_preview_gains
from walking.pattern.trajectory import WalkingTrajectory
from walking.timing import LoopTiming

#: A balance strategy of the controller (one kind today).
Stabilizer = FlexibilityStabilizer

#: (references, windows, uncapped Δ_odom (3, 3), odom left ankle (3, 3), q or None) ->
#: (capped Δ_odom (3, 3), requested δ_local (3,)).
CapPolicy = Callable[
    [WorkingReferences, CorrectionWindows, np.ndarray, np.ndarray, "np.ndarray | None"],
    tuple[np.ndarray, np.ndarray],
]


def fixed_cap_policy(cap_xyyaw: np.ndarray) -> CapPolicy:
    """The paper's fixed per-axis cap (see walking.correction.blend.cap_correction)."""
    caps = np.asarray(cap_xyyaw, dtype=float)

    def policy(references, windows, delta_odom, odom_left, q):
        return cap_correction(delta_odom, odom_left, caps)

    return policy


@dataclass(frozen=True)
class ControllerParameters:
    """Settings of the controller.

    Attributes:
        correct: Whether the correction layer rewrites the references (False: open loop).
        scheme: The correction strategy (:class:`~walking.control.scheme.PaperScheme` or
            :class:`~walking.control.scheme.DriftAwareScheme`).
        gates: Which estimates may be used.
        timing: Rates of the loop (configuration stream, estimator, history length).
    """

    correct: bool = True
    scheme: CorrectionScheme = field(default_factory=DriftAwareScheme)
    gates: EstimateGates = field(default_factory=EstimateGates)
    timing: LoopTiming = field(default_factory=LoopTiming)

    def __post_init__(self) -> None:
        if not isinstance(self.correct, bool):
            raise ParameterError(f"ControllerParameters.correct={self.correct!r} must be a bool")
        for name, kind in (("gates", EstimateGates), ("timing", LoopTiming)):
            if not isinstance(getattr(self, name), kind):
                raise ParameterError(
                    f"ControllerParameters.{name} must be a {kind.__name__}, got "
                    f"{type(getattr(self, name)).__name__}"
                )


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
        predicted_landings: Landings whose predicted drift is folded into δ (drift-aware).
    """

    time_s: float
    capture_time_s: float
    requested_xyyaw: np.ndarray
    applied_xyyaw: np.ndarray
    t1_s: float
    t2_s: float
    predicted_landings: int = 0


class Controller:
    """Walks a pattern, estimates its drift from sensor estimates and corrects it.

    Args:
        trajectory: The planned walk (world frame = initial odom frame).
        executor: Reference-level (default) or full-stack executor of the body.
        parameters: Correction scheme, gates, timing.
        cap_policy: How a requested correction is capped (default: the fixed per-axis cap of
            the scheme; see walking.correction.feasibility for the adaptive one).
        stabilizer: Balance feedback from the robot's own measurements
            (:class:`~walking.control.stabilizer.FlexibilityStabilizer`), or None (a rigid
            robot that follows its kinematics exactly needs none). It needs the full-stack
            executor and a :meth:`sense` before each :meth:`act`.

    Raises:
        ParameterError: If a stabilizer is given with the reference-level executor.
    """

    def __init__(
        self,
        trajectory: WalkingTrajectory,
        executor: ReferenceExecutor | StackExecutor | None = None,
        parameters: ControllerParameters | None = None,
        cap_policy: CapPolicy | None = None,
        stabilizer: Stabilizer | None = None,
    ) -> None:
        self.trajectory = trajectory
        self.executor = executor or ReferenceExecutor()
        if stabilizer is not None and self.executor.robot is None:
            raise ParameterError(
                "a stabilizer moves the body's CoM through the whole-body IK: give the "
                "controller a StackExecutor, or no stabilizer"
            )
        self.stabilizer = stabilizer
        self._measurement: Proprioception | None = None
        self.parameters = parameters or ControllerParameters()
        scheme = self.parameters.scheme
        self.correction = scheme.correction
        self.cap_policy = cap_policy or fixed_cap_policy(self.correction.cap_xyyaw)
        self.references = WorkingReferences.from_trajectory(trajectory)
        dt = self.references.dt_s
        robot = self.executor.robot
        nq = robot.model.nq if robot is not None else 0
        timing = self.parameters.timing
        self.history = PoseHistory(timing.history_ticks(dt), dt, nq)
        self.estimation: Estimation = scheme.estimation(
            self.history, robot, self.parameters.gates, timing, dt
        )
        self.gains: PreviewGains | None = (
            compute_preview_gains(trajectory.parameters)
            if self.correction.com_mode == "lipm"
            else None
        )
        settle = scheme.settle() if self.parameters.correct else None
        self._settle = None if settle is None else FinalSettle(self, settle)
        self.corrections: list[CorrectionRecord] = []
        self.tick = 0

    # ------------------------------------------------------------------ segments

    def start(self) -> Segment:
        """Place the body on the first references; returns the planned segment."""
        self.executor.start(self.references)
        return Segment(
            self.references,
            se2_from_se3(self.trajectory.left_ankle),
            self.parameters.correct,
        )

    def next_segment(self) -> Segment | None:
        """The next settle steps to walk after a segment, None when the walk is over."""
        return None if self._settle is None else self._settle.next_segment()

    @property
    def settle_steps(self) -> list[SettleStep]:
        """The corrective pairs of steps walked after the planned walk."""
        return [] if self._settle is None else list(self._settle.steps)

    @property
    def settle_reason(self) -> str:
        """Why the settle stopped ("" when it did not run)."""
        return "" if self._settle is None else self._settle.reason

    @property
    def final_references(self) -> WorkingReferences:
        """The references walked last: the last settle step's, else the walk's own."""
        for step in reversed(self.settle_steps):
            if step.references is not None:
                return step.references
        return self.references

    # ------------------------------------------------------------------ one tick

    @property
    def senses(self) -> bool:
        """Whether the controller needs the robot's :class:`Proprioception` before each act."""
        return self.stabilizer is not None

    def sense(self, measurement: Proprioception) -> None:
        """Take the robot's encoders, foot wrenches and IMU of the tick (before :meth:`act`)."""
        self._measurement = measurement

    def act(self, segment: Segment, index: int) -> BodyCommand:
        """Move the body to sample ``index`` of ``segment``; the tick clock advances.

        Raises:
            ParameterError: With a stabilizer, if no measurement was sensed yet.
        """
        self.tick += 1
        adjustment = None
        if self.stabilizer is not None:
            if self._measurement is None:
                raise ParameterError(
                    "the controller's stabilizer needs the robot's measurement: call "
                    "sense(proprioception) before act()"
                )
            adjustment = self.stabilizer.adjust(
                segment.references, index, self.executor.configuration, self._measurement
            )
        state = (
            self.executor.step(segment.references, index)
            if adjustment is None
            else self.executor.step(segment.references, index, adjustment)
        )
        side = segment.landing_side.get(index)
        foot = None
        if side is not None:
            foot = se2_from_se3(state.left_ankle if side == "left" else state.right_ankle)
            self.estimation.add_landing(self.tick - 1, foot)
            self._share_belief()
        return BodyCommand(state, se2_from_se3(state.left_ankle), side, foot)

    def _share_belief(self) -> None:
        """Give the executor the current belief of world_M_odom (it aims the gaze by it)."""
        belief = self.estimation.belief(self.tick - 1)
        if belief is not None:
            self.executor.believe(se3_from_se2(belief.transform_odom_to_world))

    def remember(self, command: BodyCommand) -> None:
        """Store the tick's own left ankle and configuration (latency compensation)."""
        self.history.push(self.tick - 1, command.left_ankle_floor, command.state.q)

    def configuration(self, time_s: float, command: BodyCommand) -> ConfigurationMessage | None:
        """The configuration message of the tick (None without a joint configuration).

        With a stabilizer, the configuration is turned by the IMU's measured tilt (the body's
        attitude the controller knows beyond its kinematics: the paper's z, roll and pitch of
        the camera come from it).
        """
        q = command.state.q
        if q is None:
            return None
        if self.stabilizer is not None:
            q = self.stabilizer.believed_configuration(q)
        return ConfigurationMessage(time_s, q.copy())

    def receive(self, estimates: Sequence[PoseEstimate], time_s: float) -> None:
        """Take the estimates delivered at ``time_s`` [s] into the estimation (and the new
        belief to the executor)."""
        self.estimation.receive(estimates, time_s)
        if estimates:
            self._share_belief()

    def belief(self) -> OdomBelief | None:
        """The belief of world_M_odom at the current tick (None before any estimate)."""
        return self.estimation.belief(self.tick - 1)

    def counters(self) -> EstimationCounters:
        """What the gates did so far."""
        return self.estimation.counters()

    def correct(self, segment: Segment, index: int, q: np.ndarray | None) -> None:
        """Start a correction at sample ``index`` if the scheme schedules one there."""
        if not segment.correct or index < segment.next_allowed:
            return
        windows = self.parameters.scheme.windows(segment.references, index)
        if windows is None:
            return
        record = self._correct(segment, windows, q)
        if record is not None:
            self.corrections.append(record)
            segment.next_allowed = windows.t2_index

    def _correct(
        self, segment: Segment, windows: CorrectionWindows, q: np.ndarray | None
    ) -> CorrectionRecord | None:
        """Compute, cap and apply one correction at sample ``windows.start_index``."""
        refs = segment.references
        k, dt = windows.start_index, refs.dt_s
        belief = self.estimation.belief(self.tick - 1)
        if belief is None:
            return None
        reference_left = se2_from_se3(refs.left_ankle[k])
        delta = odom_correction(
            belief.transform_odom_to_world, segment.plan_left_ankle[k], reference_left
        )
        # Δ = W⁻¹ · x_plan · x_odom⁻¹ · P⁻¹, P = Π F_i B F_i⁻¹ over the landings up to t2
        # (the corrected feet land at Δ·F_i, hence the order).
        ends = refs.swing_end_index
        landing = np.flatnonzero((ends > k) & (ends <= windows.t2_index))
        feet = [se2_from_se3(refs.ankle(refs.swing_side(j))[ends[j]]) for j in landing]
        drift = self.estimation.predicted_drift(feet)
        if drift is not None:
            delta = delta @ se2_inverse(drift)
        capped, requested = self.cap_policy(refs, windows, delta, reference_left, q)
        com_mode = self.correction.com_mode
        capped, _ = keep_zmp_inside(refs, windows, capped, com_mode, self.gains)  # balance first
        apply_correction(refs, windows, capped, com_mode, self.gains)
        applied = xyyaw_from_se2(se2_inverse(reference_left) @ capped @ reference_left)
        return CorrectionRecord(
            float((self.tick - 1) * dt),
            belief.capture_time_s,
            requested,
            applied,
            windows.t1_index * dt,
            windows.t2_index * dt,
            0 if drift is None else len(feet),
        )
