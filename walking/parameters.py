"""The one parameter set of the walking pattern generator and the footstep planner.

Defaults are the HRP-2 figures of jrl-walkgen / sot-pattern-generator and of the paper
(REFERENCE.md §2-§3): 5 ms control period, Kajita preview control over 1.6 s with Q = 1,
R = 1e-6, 0.78 s single support and 0.02 s double support, 5 cm swing height.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from walking.errors import ParameterError
from walking.geometry2d import points_in_convex_polygon

# Sole of the LEFT foot in the left ankle frame (x forward, y left = outer side) [m]:
# +0.130 front, -0.100 back, +0.075 outer, -0.056 inner. The right sole is its mirror (y -> -y).
HRP2_LEFT_SOLE_VERTICES_M: tuple[tuple[float, float], ...] = (
    (0.130, 0.075),
    (-0.100, 0.075),
    (-0.100, -0.056),
    (0.130, -0.056),
)


@dataclass(frozen=True)
class WalkingParameters:
    """Timing, preview-control, gait-limit and foot-geometry parameters of a walk.

    All lengths in metres, durations in seconds, angles in radians. Step limits are expressed in
    the frame of the previous stance foot (x forward, y toward the side of the moving foot).

    Attributes:
        dt_s: Control / sampling period [s].
        preview_horizon_s: Preview window of the ZMP preview controller [s] (1.6 s = 320 samples
            at 5 ms).
        preview_Q: Weight of the ZMP tracking error in the preview-control cost [1/m^2].
        preview_R: Weight of the CoM jerk in the preview-control cost [s^6/m^2].
        com_height_m: Constant height of the linear inverted pendulum (CoM above the ground) [m].
        gravity_m_s2: Gravity acceleration [m/s^2].
        single_support_s: Duration of each single-support phase, i.e. of each swing [s].
        double_support_s: Duration of the double-support phase between two steps [s]; the ZMP
            reference is transferred linearly from one foot to the next during it.
        initial_double_support_s: Double support before the first swing [s]; the ZMP reference
            stays at the centre of the feet, then moves to the first stance foot during the last
            ``double_support_s`` of it.
        final_double_support_s: Double support after the last landing [s]; the ZMP reference moves
            to the centre of the final feet during its first ``double_support_s``, then stays, so
            the CoM comes to rest there.
        swing_height_m: Peak height of the swing ankle above its ground height [m].
        stance_width_m: Lateral distance between the ankles of two feet side by side [m]
            (HRP-2 half-sitting: 0.19).
        min_lateral_step_m: Smallest lateral ankle distance between consecutive feet [m].
        max_lateral_step_m: Largest lateral ankle distance between consecutive feet [m].
        max_forward_step_m: Largest forward ankle displacement between consecutive feet [m]; the
            planner also uses it as its stride (forward advance per step along the path).
        max_backward_step_m: Largest backward ankle displacement between consecutive feet [m].
        max_yaw_step_rad: Largest yaw difference between consecutive feet [rad].
        sole_vertices_m: Left sole polygon in the left ankle frame, (K, 2) counter-clockwise [m];
            the right sole is its mirror image.
        ankle_height_m: Height of the ankle axis above the sole [m].
        zmp_offset_m: ZMP reference in the stance sole, relative to the ankle projection,
            (forward, outward) [m]; outward is +y for the left foot and -y for the right foot.
        clearance_m: Smallest distance between a sole and an obstacle, landing or swinging [m].
        planner_margin_m: Extra radius added to the planner's body disk to absorb the cut corners
            between footsteps along a turning path [m].
    """

    dt_s: float = 0.005
    preview_horizon_s: float = 1.6
    preview_Q: float = 1.0  # noqa: N815 (the controller literature names it Q)
    preview_R: float = 1e-6  # noqa: N815 (the controller literature names it R)
    com_height_m: float = 0.8077
    gravity_m_s2: float = 9.81
    single_support_s: float = 0.78
    double_support_s: float = 0.02
    initial_double_support_s: float = 1.0
    final_double_support_s: float = 1.6
    swing_height_m: float = 0.05
    stance_width_m: float = 0.19
    min_lateral_step_m: float = 0.16
    max_lateral_step_m: float = 0.30
    max_forward_step_m: float = 0.25
    max_backward_step_m: float = 0.10
    max_yaw_step_rad: float = 0.3
    sole_vertices_m: tuple[tuple[float, float], ...] = field(default=HRP2_LEFT_SOLE_VERTICES_M)
    ankle_height_m: float = 0.105
    zmp_offset_m: tuple[float, float] = (0.0, 0.0)
    clearance_m: float = 0.05
    planner_margin_m: float = 0.02

    def __post_init__(self) -> None:
        for item in fields(self):
            if item.name in ("sole_vertices_m", "zmp_offset_m"):
                continue
            value = getattr(self, item.name)
            if (
                not isinstance(value, (int, float))
                or isinstance(value, bool)
                or not math.isfinite(value)
            ):
                raise ParameterError(
                    f"WalkingParameters.{item.name}={value!r} must be a finite number"
                )
        positive = (
            "dt_s",
            "preview_horizon_s",
            "preview_Q",
            "preview_R",
            "com_height_m",
            "gravity_m_s2",
            "single_support_s",
            "double_support_s",
            "swing_height_m",
            "stance_width_m",
            "max_forward_step_m",
            "max_yaw_step_rad",
            "ankle_height_m",
        )
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise ParameterError(
                    f"WalkingParameters.{name}={getattr(self, name)!r} must be > 0"
                )
        for name in ("max_backward_step_m", "clearance_m", "planner_margin_m"):
            if getattr(self, name) < 0.0:
                raise ParameterError(
                    f"WalkingParameters.{name}={getattr(self, name)!r} must be >= 0"
                )
        for name in ("single_support_s", "double_support_s"):
            self._check_multiple_of_dt(name)
        for name in ("initial_double_support_s", "final_double_support_s"):
            if getattr(self, name) < self.double_support_s:
                raise ParameterError(
                    f"WalkingParameters.{name}={getattr(self, name)!r} must be >= "
                    f"double_support_s={self.double_support_s!r} (the ZMP transfer happens in it)"
                )
            self._check_multiple_of_dt(name)
        if self.preview_horizon_s < self.step_duration_s:
            raise ParameterError(
                f"WalkingParameters.preview_horizon_s={self.preview_horizon_s!r} is shorter than "
                f"one step (single_support_s + double_support_s = {self.step_duration_s!r} s); "
                "the preview must see at least the next step"
            )
        if self.preview_horizon_s < 2.0 * self.dt_s:
            raise ParameterError(
                f"WalkingParameters.preview_horizon_s={self.preview_horizon_s!r} must cover at "
                f"least two samples of dt_s={self.dt_s!r}"
            )
        if not 0.0 < self.min_lateral_step_m <= self.stance_width_m <= self.max_lateral_step_m:
            raise ParameterError(
                "lateral step limits must satisfy 0 < min_lateral_step_m <= stance_width_m <= "
                f"max_lateral_step_m, got {self.min_lateral_step_m!r} <= "
                f"{self.stance_width_m!r} <= {self.max_lateral_step_m!r}"
            )
        if self.max_yaw_step_rad > math.pi / 2:
            raise ParameterError(
                f"WalkingParameters.max_yaw_step_rad={self.max_yaw_step_rad!r} must be in (0, pi/2]"
            )
        if self.swing_height_m >= self.com_height_m:
            raise ParameterError(
                f"WalkingParameters.swing_height_m={self.swing_height_m!r} must be below "
                f"com_height_m={self.com_height_m!r}"
            )
        self._check_sole()
        offset = np.asarray(self.zmp_offset_m, dtype=float)
        if offset.shape != (2,) or not np.all(np.isfinite(offset)):
            raise ParameterError(
                f"WalkingParameters.zmp_offset_m={self.zmp_offset_m!r} must be 2 finite numbers "
                "(forward, outward) [m]"
            )
        if not points_in_convex_polygon(offset[None, :], self.sole_polygon_m("left"))[0]:
            raise ParameterError(
                f"WalkingParameters.zmp_offset_m={self.zmp_offset_m!r} lies outside the sole "
                f"polygon {self.sole_vertices_m!r}; choose a point inside the sole"
            )

    def _check_multiple_of_dt(self, name: str) -> None:
        value = getattr(self, name)
        ratio = value / self.dt_s
        if abs(ratio - round(ratio)) > 1e-6:
            raise ParameterError(
                f"WalkingParameters.{name}={value!r} must be a multiple of dt_s={self.dt_s!r} "
                f"(got {ratio:.4f} samples)"
            )

    def _check_sole(self) -> None:
        sole = np.asarray(self.sole_vertices_m, dtype=float)
        if sole.ndim != 2 or sole.shape[1] != 2 or sole.shape[0] < 3:
            raise ParameterError(
                f"WalkingParameters.sole_vertices_m has shape {sole.shape}, expected (K>=3, 2)"
            )
        if not np.all(np.isfinite(sole)):
            raise ParameterError("WalkingParameters.sole_vertices_m holds non-finite values")
        edges = np.roll(sole, -1, axis=0) - sole
        following = np.roll(edges, -1, axis=0)
        cross = edges[:, 0] * following[:, 1] - edges[:, 1] * following[:, 0]
        if not np.all(cross > 0.0):
            raise ParameterError(
                "WalkingParameters.sole_vertices_m must be a strictly convex counter-clockwise "
                f"polygon, got {self.sole_vertices_m!r}"
            )
        if not np.all(sole.min(axis=0) < 0.0) or not np.all(sole.max(axis=0) > 0.0):
            raise ParameterError(
                "WalkingParameters.sole_vertices_m must contain the ankle projection (0, 0), "
                f"got {self.sole_vertices_m!r}"
            )

    @property
    def step_duration_s(self) -> float:
        """Duration of one step: single support plus double support [s]."""
        return self.single_support_s + self.double_support_s

    @property
    def preview_samples(self) -> int:
        """Number of preview samples N = horizon / dt (320 by default)."""
        return round(self.preview_horizon_s / self.dt_s)

    @property
    def omega_rad_s(self) -> float:
        """LIPM natural frequency sqrt(g / z_c) [1/s]."""
        return math.sqrt(self.gravity_m_s2 / self.com_height_m)

    def sole_polygon_m(self, side: str) -> np.ndarray:
        """Sole polygon of one foot in its own ankle frame, counter-clockwise.

        Args:
            side: ``"left"`` or ``"right"``.

        Returns:
            (K, 2) vertices [m].

        Raises:
            ParameterError: If ``side`` is neither ``"left"`` nor ``"right"``.
        """
        sole = np.asarray(self.sole_vertices_m, dtype=float)
        if side == "left":
            return sole.copy()
        if side == "right":
            return (sole * np.array([1.0, -1.0]))[::-1].copy()
        raise ParameterError(f"side={side!r} is not a foot side; valid: 'left', 'right'")

    def zmp_offset_in_foot_m(self, side: str) -> np.ndarray:
        """ZMP reference point in the ankle frame of the given foot, (2,) [m]."""
        forward, outward = self.zmp_offset_m
        if side == "left":
            return np.array([forward, outward], dtype=float)
        if side == "right":
            return np.array([forward, -outward], dtype=float)
        raise ParameterError(f"side={side!r} is not a foot side; valid: 'left', 'right'")

    def with_alternative_timing(self) -> WalkingParameters:
        """Return a copy with the alternative 0.7 s single / 0.1 s double support timing."""
        return replace(self, single_support_s=0.7, double_support_s=0.1)
