"""Pinhole cameras and the stereo rig, in optical frames (x right, y down, z forward).

Pixel coordinates have their origin at the centre of the top-left pixel (OpenCV convention), so the
image centre of a 320-pixel-wide image is at u = 159.5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sotnav.world.errors import ProjectionError


def _as_points(points_world: np.ndarray, name: str) -> np.ndarray:
    points = np.asarray(points_world, dtype=float)
    if points.ndim == 1 and points.shape == (3,):
        points = points[None, :]
    if points.ndim != 2 or points.shape[1] != 3 or not np.all(np.isfinite(points)):
        raise ProjectionError(
            f"{name} must be finite points of shape (N, 3) [m], got {points.shape}"
        )
    return points


def as_transform(transform: np.ndarray, name: str) -> np.ndarray:
    """Validate a homogeneous rigid transform (4, 4) and return it as float64.

    Raises:
        ProjectionError: If the shape is wrong, entries are not finite, the last row is not
            (0, 0, 0, 1) or the rotation block is not orthonormal with determinant +1.
    """
    matrix = np.asarray(transform, dtype=float)
    if matrix.shape != (4, 4) or not np.all(np.isfinite(matrix)):
        raise ProjectionError(f"{name} must be a finite (4, 4) transform, got shape {matrix.shape}")
    rot = matrix[:3, :3]
    if not np.allclose(matrix[3], (0.0, 0.0, 0.0, 1.0)) or not np.allclose(
        rot.T @ rot, np.eye(3), atol=1e-6
    ):
        raise ProjectionError(
            f"{name} is not a rigid transform (last row must be 0 0 0 1, rotation orthonormal)"
        )
    if np.linalg.det(rot) < 0.0:
        raise ProjectionError(f"{name} has a reflection (det R < 0); pass a proper rotation")
    return matrix


@dataclass(frozen=True)
class PinholeCamera:
    """A pinhole camera without distortion.

    Attributes:
        width: Image width [px].
        height: Image height [px].
        fx: Horizontal focal length [px].
        fy: Vertical focal length [px].
        cx: Principal point column [px].
        cy: Principal point row [px].
        near_m: Points closer than this along z are not visible [m].
    """

    width: int = 320
    height: int = 240
    fx: float = 160.0
    fy: float = 160.0
    cx: float = 159.5
    cy: float = 119.5
    near_m: float = 0.02

    def __post_init__(self) -> None:
        if self.width < 2 or self.height < 2:
            raise ProjectionError(f"image size {self.width}x{self.height} must be at least 2x2 px")
        values = (self.fx, self.fy, self.cx, self.cy, self.near_m)
        if not all(math.isfinite(v) for v in values) or min(self.fx, self.fy, self.near_m) <= 0:
            raise ProjectionError(
                f"intrinsics fx={self.fx}, fy={self.fy}, near={self.near_m} must be finite, > 0"
            )

    @classmethod
    def from_fov(
        cls, width: int = 320, height: int = 240, horizontal_fov_rad: float = math.pi / 2
    ) -> PinholeCamera:
        """Square-pixel camera with the principal point at the image centre.

        Args:
            width: Image width [px].
            height: Image height [px].
            horizontal_fov_rad: Horizontal field of view [rad], in (0, π).
        """
        if not 0.0 < horizontal_fov_rad < math.pi:
            raise ProjectionError(f"horizontal_fov_rad={horizontal_fov_rad} must be in (0, pi)")
        f = 0.5 * width / math.tan(0.5 * horizontal_fov_rad)
        return cls(width, height, f, f, 0.5 * (width - 1), 0.5 * (height - 1))

    @property
    def K(self) -> np.ndarray:
        """Intrinsic matrix (3, 3) [px]."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def points_in_camera(
        self, points_world: np.ndarray, transform_camera_to_world: np.ndarray
    ) -> np.ndarray:
        """Express world points (N, 3) [m] in the camera optical frame → (N, 3) [m]."""
        points = _as_points(points_world, "points_world")
        pose = as_transform(transform_camera_to_world, "transform_camera_to_world")
        return (points - pose[:3, 3]) @ pose[:3, :3]

    def visibility(
        self, points_world: np.ndarray, transform_camera_to_world: np.ndarray
    ) -> np.ndarray:
        """Whether points (N, 3) are in front (z ≥ near) and project inside the image → (N,) bool.

        Occlusion is not tested here; see :meth:`WorldRenderer.unoccluded`.
        """
        cam = self.points_in_camera(points_world, transform_camera_to_world)
        front = cam[:, 2] >= self.near_m
        z = np.where(front, cam[:, 2], 1.0)
        u = self.fx * cam[:, 0] / z + self.cx
        v = self.fy * cam[:, 1] / z + self.cy
        inside = (u >= -0.5) & (u < self.width - 0.5) & (v >= -0.5) & (v < self.height - 0.5)
        return front & inside

    def project(
        self, points_world: np.ndarray, transform_camera_to_world: np.ndarray
    ) -> np.ndarray:
        """Project world points (N, 3) [m] to pixels (N, 2) [px] as (u column, v row).

        Points outside the image are projected too (coordinates beyond the borders).

        Raises:
            ProjectionError: If a point is not in front of the camera (z < near); filter with
                :meth:`visibility` first.
        """
        cam = self.points_in_camera(points_world, transform_camera_to_world)
        behind = np.flatnonzero(cam[:, 2] < self.near_m)
        if behind.size:
            raise ProjectionError(
                f"{behind.size} point(s) are behind the camera or nearer than {self.near_m} m "
                f"(first index {behind[0]}); filter them with PinholeCamera.visibility"
            )
        return np.stack(
            [self.fx * cam[:, 0] / cam[:, 2] + self.cx, self.fy * cam[:, 1] / cam[:, 2] + self.cy],
            axis=1,
        )


@dataclass(frozen=True)
class StereoRig:
    """Two identical rectified pinhole cameras; the right one sits at +baseline along left x.

    Attributes:
        camera: Intrinsics shared by both cameras.
        baseline_m: Distance between the optical centres [m].
    """

    camera: PinholeCamera = PinholeCamera()
    baseline_m: float = 0.144

    def __post_init__(self) -> None:
        if not math.isfinite(self.baseline_m) or self.baseline_m <= 0.0:
            raise ProjectionError(f"baseline_m={self.baseline_m} must be a positive number [m]")

    @property
    def transform_right_to_left(self) -> np.ndarray:
        """Pose (4, 4) of the right optical frame in the left optical frame."""
        pose = np.eye(4)
        pose[0, 3] = self.baseline_m
        return pose

    def camera_poses(self, transform_left_to_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World poses (4, 4) of the (left, right) optical frames from the left camera's pose."""
        left = as_transform(transform_left_to_world, "transform_left_to_world")
        return left, left @ self.transform_right_to_left

    def disparity_px(self, depth_m: np.ndarray) -> np.ndarray:
        """Disparity u_left − u_right [px] of points at optical depth ``depth_m`` [m]."""
        return self.camera.fx * self.baseline_m / np.asarray(depth_m, dtype=float)


def look_at_transform(
    eye_world: np.ndarray, target_world: np.ndarray, up_world: np.ndarray = (0.0, 0.0, 1.0)
) -> np.ndarray:
    """Camera-to-world transform (4, 4) of an optical frame at ``eye`` looking at ``target``.

    Raises:
        ProjectionError: If eye and target coincide or the view direction is parallel to ``up``.
    """
    eye = np.asarray(eye_world, dtype=float)
    forward = np.asarray(target_world, dtype=float) - eye
    norm = np.linalg.norm(forward)
    if norm < 1e-9:
        raise ProjectionError("look_at_transform: eye and target coincide")
    z = forward / norm
    x = np.cross(z, np.asarray(up_world, dtype=float))
    if np.linalg.norm(x) < 1e-9:
        raise ProjectionError("look_at_transform: view direction is parallel to up")
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    pose[:3, 3] = eye
    return pose


def forward_camera_transform(
    position_world: np.ndarray, yaw_rad: float = 0.0, pitch_down_rad: float = 0.0
) -> np.ndarray:
    """Camera-to-world transform (4, 4) of an optical frame heading ``yaw`` and pitched down.

    Args:
        position_world: Optical centre (3,) [m].
        yaw_rad: Heading of the view direction about world z [rad] (0 looks along +x).
        pitch_down_rad: Downward tilt of the view direction [rad].
    """
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    cp, sp = math.cos(pitch_down_rad), math.sin(pitch_down_rad)
    forward = np.array([c * cp, s * cp, -sp])
    return look_at_transform(position_world, np.asarray(position_world, dtype=float) + forward)
