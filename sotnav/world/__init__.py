"""The indoor world of the experiment and a CPU stereo renderer.

* :func:`load_world` reads a world file (``sotnav/data/worlds/*.json``) into a :class:`World`:
  textured rectangles and boxes, textureless surfaces, obstacles' floor footprints, landmarks, the
  shelf-top target and the start/goal poses.
* :class:`WorldRenderer` renders monochrome images and depth from pinhole cameras
  (:class:`PinholeCamera`, :class:`StereoRig`) without a GPU.
"""

from __future__ import annotations

from sotnav.world.camera import (
    PinholeCamera,
    StereoRig,
    forward_camera_transform,
    look_at_transform,
)
from sotnav.world.errors import (
    ProjectionError,
    TextureError,
    UnknownWorldError,
    WorldError,
    WorldFormatError,
)
from sotnav.world.loader import load_world, shipped_world_names, world_from_dict
from sotnav.world.model import (
    Appearance,
    Box,
    Obstacle,
    Pose2D,
    Rectangle,
    Target,
    TextureSpec,
    World,
)
from sotnav.world.renderer import RenderedView, RenderParams, StereoView, WorldRenderer

__all__ = [
    "Appearance",
    "Box",
    "Obstacle",
    "PinholeCamera",
    "Pose2D",
    "ProjectionError",
    "Rectangle",
    "RenderParams",
    "RenderedView",
    "StereoRig",
    "StereoView",
    "Target",
    "TextureError",
    "TextureSpec",
    "UnknownWorldError",
    "World",
    "WorldError",
    "WorldFormatError",
    "WorldRenderer",
    "forward_camera_transform",
    "load_world",
    "look_at_transform",
    "shipped_world_names",
    "world_from_dict",
]
