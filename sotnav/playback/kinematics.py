"""Forward kinematics of sampled configurations, as homogeneous matrices and quaternions."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation


def joint_placements(model: pin.Model, qs: np.ndarray, joint_ids: Sequence[int]) -> np.ndarray:
    """World placements world_M_joint of some joints for each configuration.

    Args:
        model: Pinocchio model.
        qs: (F, nq) configurations.
        joint_ids: J joint indices of ``model``.

    Returns:
        (F, J, 4, 4) homogeneous transforms [m] mapping joint-frame points into the world.
    """
    data = model.createData()
    ids = list(joint_ids)
    out = np.empty((qs.shape[0], len(ids), 4, 4))
    if not ids:
        return out
    for k, q in enumerate(qs):
        pin.forwardKinematics(model, data, q)
        out[k] = [data.oMi[j].homogeneous for j in ids]
    return out


def positions_and_quaternions(transforms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split (..., 4, 4) rigid transforms into positions and three.js-ordered quaternions.

    Args:
        transforms: (..., 4, 4) homogeneous transforms.

    Returns:
        positions (..., 3) [m] and quaternions (..., 4) ordered (x, y, z, w), as three.js wants.
    """
    lead = transforms.shape[:-2]
    rotations = transforms[..., :3, :3].reshape(-1, 3, 3)
    quaternions = Rotation.from_matrix(rotations).as_quat().reshape(*lead, 4)
    return transforms[..., :3, 3].copy(), quaternions
