"""Executors of the walking references: how the controller's body follows them.

Both report, at each control tick, the controller-frame (odom) ankle poses reached and, for the
full stack, the joint configuration:

* :class:`ReferenceExecutor`: the ankles and the CoM follow the references exactly (fast; for
  tests and multi-seed sweeps). It has no joint configuration.
* :class:`StackExecutor`: the HRP-2 walking stack (walking.whole_body.walking_stack) at the control
  rate; the
  ankle poses come from the integrated configuration's kinematics (errors of order 1e-5 m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from sot.hqp import SolveStatus
from walking.control.stabilizer import ComAdjustment
from walking.correction.working_references import WorkingReferences
from walking.errors import ParameterError
from walking.whole_body.walking_stack import WalkingStack, pose_velocity_at


@dataclass(frozen=True)
class ExecutedState:
    """What the body reached at a tick (odom frame).

    Attributes:
        left_ankle: (4, 4) odom_M_left_ankle.
        right_ankle: (4, 4) odom_M_right_ankle.
        q: (nq,) configuration, or None for the reference-level executor.
    """

    left_ankle: np.ndarray
    right_ankle: np.ndarray
    q: np.ndarray | None


class ReferenceExecutor:
    """The body is exactly at its references (no joint configuration)."""

    robot = None
    failed_ticks = 0

    def start(self, references: WorkingReferences) -> None:
        """Nothing to initialize."""

    def believe(self, transform_odom_to_world: np.ndarray) -> None:
        """Nothing to aim (no joints)."""

    def step(
        self, references: WorkingReferences, index: int, adjustment: ComAdjustment | None = None
    ) -> ExecutedState:
        """The state at sample ``index``: the references themselves (no adjustment applies)."""
        return ExecutedState(
            references.left_ankle[index].copy(), references.right_ankle[index].copy(), None
        )


class StackExecutor:
    """Runs the walking stack tick by tick on the (possibly rewritten) references.

    Args:
        stack: The walking stack of the robot.
    """

    def __init__(self, stack: WalkingStack) -> None:
        self.stack = stack
        self.robot = stack.robot
        model = stack.robot.model
        self._data = model.createData()
        self._left_id = model.getFrameId(stack.robot.frames.left_ankle)
        self._right_id = model.getFrameId(stack.robot.frames.right_ankle)
        self._q: np.ndarray | None = None
        self.failed_ticks = 0

    def start(self, references: WorkingReferences) -> None:
        """Place half-sitting on the first ankle references and settle on them."""
        left, right = references.left_ankle[0], references.right_ankle[0]
        q = self.stack.initial_configuration(left, right)
        self.stack.set_references(left, right, references.com_m[0, :2])
        self._q = self.stack.settle(q, references.dt_s)

    def _ankles(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        model = self.robot.model
        pin.framesForwardKinematics(model, self._data, q)
        return (
            self._data.oMf[self._left_id].homogeneous.copy(),
            self._data.oMf[self._right_id].homogeneous.copy(),
        )

    @property
    def configuration(self) -> np.ndarray:
        """(nq,) the configuration the stack reached (the one :meth:`step` reports next).

        Raises:
            ParameterError: If :meth:`start` was not called.
        """
        if self._q is None:
            raise ParameterError("StackExecutor.configuration read before start(references)")
        return self._q

    def believe(self, transform_odom_to_world: np.ndarray) -> None:
        """Aim the stack's world-fixed targets (the gaze) by the (4, 4) believed world_M_odom."""
        self.stack.aim_gaze(transform_odom_to_world)

    def step(
        self, references: WorkingReferences, index: int, adjustment: ComAdjustment | None = None
    ) -> ExecutedState:
        """Report the configuration reached at ``index``, then run the stack on its references.

        ``adjustment`` (a stabilizer's) moves the tick's CoM reference and its velocity.

        Raises:
            ParameterError: If :meth:`start` was not called.
        """
        if self._q is None:
            raise ParameterError("StackExecutor.step called before start(references)")
        q = self._q
        left, right = self._ankles(q)
        state = ExecutedState(left, right, q.copy())
        dt = references.dt_s
        left_twist = pose_velocity_at(references.left_ankle, index, dt)
        right_twist = pose_velocity_at(references.right_ankle, index, dt)
        com = references.com_m[index, :2]
        com_velocity = references.com_velocity_m_s[index, :2]
        if adjustment is not None:
            com = com + adjustment.com_offset_m
            com_velocity = com_velocity + adjustment.com_velocity_offset_m_s
        self.stack.set_references(
            references.left_ankle[index],
            references.right_ankle[index],
            com,
            left_twist,
            right_twist,
            com_velocity,
        )
        problem = self.stack.stack.build(q, dt)
        solution = self.stack.stack.solve_problem(problem)
        if solution.status == SolveStatus.FAILED:
            self.failed_ticks += 1
        self._q = self.stack.stack.integrate(q, solution.v, dt)
        return state
