"""A recorded motion: a robot model, its configurations over time and the overlays drawn with it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from sotnav.playback.checks import finite_array, strictly_increasing
from sotnav.playback.errors import RecordingError
from sotnav.playback.overlays import Overlays

#: Tolerance on the norm of quaternion / (cos, sin) blocks of a configuration.
UNIT_NORM_TOLERANCE: float = 1e-6


def _unit_norm_blocks(model: pin.Model) -> list[tuple[str, int, int]]:
    """(joint name, first index, length) of every configuration block that must have unit norm."""
    blocks: list[tuple[str, int, int]] = []
    for joint_id in range(1, model.njoints):
        joint = model.joints[joint_id]
        if joint.nq == joint.nv:
            continue
        shortname = joint.shortname()
        length = 2 if ("RUB" in shortname or "Planar" in shortname) else 4
        blocks.append((model.names[joint_id], joint.idx_q + joint.nq - length, length))
    return blocks


@dataclass(frozen=True, eq=False)
class Recording:
    """A robot motion sampled at N instants, with its overlays.

    Attributes:
        model: Pinocchio kinematic model of the robot (any robot, free-flyer or fixed base).
        visual_model: Pinocchio geometry model drawn for the robot (visual or collision model).
        times_s: (N,) strictly increasing sample times [s].
        qs: (N, model.nq) configurations; quaternion blocks must have unit norm.
        overlays: What to draw with the robot; defaults to a floor only.
        robot_name: Name that ``robots.load_robot`` resolves to this model, needed to save the
            recording with :func:`sotnav.playback.save_run`; None if the model has no name.
    """

    model: pin.Model
    visual_model: pin.GeometryModel
    times_s: Any
    qs: Any
    overlays: Overlays = field(default_factory=Overlays)
    robot_name: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.model, pin.Model):
            raise RecordingError(
                f"Recording.model must be a pinocchio.Model, got {type(self.model).__name__}"
            )
        if not isinstance(self.visual_model, pin.GeometryModel):
            raise RecordingError(
                "Recording.visual_model must be a pinocchio.GeometryModel, got "
                f"{type(self.visual_model).__name__}"
            )
        if not isinstance(self.overlays, Overlays):
            raise RecordingError(
                f"Recording.overlays must be an Overlays, got {type(self.overlays).__name__}"
            )
        times = finite_array(self.times_s, "Recording.times_s", (None,))
        if times.size == 0:
            raise RecordingError("Recording.times_s is empty; a recording needs >= 1 sample")
        strictly_increasing(times, "Recording.times_s")
        qs = finite_array(self.qs, "Recording.qs", (times.size, self.model.nq))
        self._check_unit_blocks(qs)
        self._check_geometry_parents()
        self.overlays.check_samples(times.size)
        object.__setattr__(self, "times_s", times)
        object.__setattr__(self, "qs", qs)

    def _check_unit_blocks(self, qs: np.ndarray) -> None:
        for joint_name, start, length in _unit_norm_blocks(self.model):
            norms = np.linalg.norm(qs[:, start : start + length], axis=1)
            bad = np.flatnonzero(np.abs(norms - 1.0) > UNIT_NORM_TOLERANCE)
            if bad.size:
                i = int(bad[0])
                raise RecordingError(
                    f"Recording.qs[{i}, {start}:{start + length}] (joint {joint_name!r}) has norm "
                    f"{norms[i]:.9g}, expected 1; normalize the configurations "
                    f"(pinocchio.normalize), {bad.size} sample(s) affected"
                )

    def _check_geometry_parents(self) -> None:
        for geometry in self.visual_model.geometryObjects:
            if not 0 <= geometry.parentJoint < self.model.njoints:
                raise RecordingError(
                    f"visual geometry {geometry.name!r} hangs on joint {geometry.parentJoint}, but "
                    f"the model has {self.model.njoints} joints; pass the geometry model built "
                    "with this kinematic model"
                )

    @property
    def n_samples(self) -> int:
        """Number N of samples."""
        return int(self.times_s.size)

    @property
    def duration_s(self) -> float:
        """Time between the first and the last sample [s]."""
        return float(self.times_s[-1] - self.times_s[0])
