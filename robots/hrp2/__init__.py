"""HRP-2 humanoid model written from published figures (see ``robots/hrp2/README.md``)."""

from robots.hrp2.loader import HRP2_FRAMES, default_urdf_path, load
from robots.hrp2.model import SOT_JOINT_ORDER

__all__ = ["HRP2_FRAMES", "SOT_JOINT_ORDER", "default_urdf_path", "load"]
