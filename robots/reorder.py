"""Renumber the joints of a pinocchio model into a requested depth-first order.

Pinocchio's URDF parser numbers sibling branches in alphabetical order of their joint names
(urdfdom keeps joints in a sorted map), so a URDF cannot by itself impose, e.g., the
Stack-of-Tasks order RLEG, LLEG, CHEST, HEAD, RARM, LARM. :func:`reorder_joints` rebuilds an
equivalent model whose joints follow a given depth-first order and remaps the frames onto
it. The result is the same mechanism with permuted ``q``/``v``
indices; frame indices are unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from robots.errors import RobotError

#: Model vectors of size nq permuted along with the joints (when present in this pinocchio).
_CONFIG_VECTORS: tuple[str, ...] = (
    "lowerPositionLimit",
    "upperPositionLimit",
    "positionLimitMargin",
)
#: Model vectors of size nv permuted along with the joints (when present in this pinocchio).
_TANGENT_VECTORS: tuple[str, ...] = (
    "lowerEffortLimit",
    "upperEffortLimit",
    "lowerVelocityLimit",
    "upperVelocityLimit",
    "lowerDryFrictionLimit",
    "upperDryFrictionLimit",
    "damping",
    "armature",
    "rotorInertia",
    "rotorGearRatio",
)


def _check_depth_first(model: pin.Model, order: Sequence[str]) -> list[int]:
    """Return the old joint ids in ``order``, checking it is a depth-first order of the tree.

    Raises:
        RobotError: If ``order`` is not a permutation of the model's joint names (universe and
            root excluded) preceded by the root, or if it is not depth-first.
    """
    names = list(model.names)
    expected = sorted(names[1:])
    if sorted(order) != expected:
        missing = sorted(set(expected) - set(order))
        extra = sorted(set(order) - set(expected))
        raise RobotError(
            f"joint order must list every joint of model {model.name!r} exactly once; "
            f"missing {missing}, unknown or repeated {extra}"
        )
    old_ids = [names.index(name) for name in order]
    stack: list[int] = [0]
    for old_id in old_ids:
        parent = model.parents[old_id]
        while stack and stack[-1] != parent:
            stack.pop()
        if not stack:
            raise RobotError(
                f"joint order is not depth-first: {names[old_id]!r} comes after leaving the "
                f"branch of its parent {names[parent]!r}; list each subtree contiguously"
            )
        stack.append(old_id)
    return old_ids


def _index_permutation(model: pin.Model, old_ids: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Return (perm_q, perm_v): new index -> old index for configuration and tangent vectors."""
    perm_q = np.concatenate(
        [np.arange(model.idx_qs[j], model.idx_qs[j] + model.nqs[j]) for j in old_ids]
    )
    perm_v = np.concatenate(
        [np.arange(model.idx_vs[j], model.idx_vs[j] + model.nvs[j]) for j in old_ids]
    )
    return perm_q.astype(int), perm_v.astype(int)


def reorder_joints(
    model: pin.Model,
    order: Sequence[str],
) -> pin.Model:
    """Rebuild ``model`` with its joints numbered in ``order``.

    Args:
        model: Source model.
        order: Every joint name except ``"universe"``, parents before children, each subtree
            listed contiguously (a depth-first order).

    Returns:
        The reordered model. Frames keep their indices, so geometry built from the same URDF
        onto the reordered model (``pin.buildGeomFromUrdfString``) attaches correctly.

    Raises:
        RobotError: If ``order`` is not a depth-first permutation of the joints.
    """
    old_ids = _check_depth_first(model, order)
    old_to_new = np.zeros(model.njoints, dtype=int)
    for new_id, old_id in enumerate(old_ids, start=1):
        old_to_new[old_id] = new_id
    reordered = pin.Model()
    reordered.name = model.name
    reordered.gravity = model.gravity
    for old_id in old_ids:
        new_id = reordered.addJoint(
            int(old_to_new[model.parents[old_id]]),
            model.joints[old_id],
            model.jointPlacements[old_id],
            model.names[old_id],
        )
        reordered.appendBodyToJoint(new_id, model.inertias[old_id], pin.SE3.Identity())
    for frame in list(model.frames)[1:]:
        reordered.addFrame(
            pin.Frame(
                frame.name,
                int(old_to_new[frame.parentJoint]),
                frame.parentFrame,
                frame.placement,
                frame.type,
                frame.inertia,
            ),
            False,
        )
    perm_q, perm_v = _index_permutation(model, old_ids)
    for attribute in _CONFIG_VECTORS + _TANGENT_VECTORS:
        if not hasattr(model, attribute):
            continue
        source = np.asarray(getattr(model, attribute))
        perm = perm_q if attribute in _CONFIG_VECTORS else perm_v
        if source.shape == perm.shape:
            setattr(reordered, attribute, source[perm].copy())
    for entry in list(model.referenceConfigurations):
        value = np.asarray(entry.data())
        reordered.referenceConfigurations[entry.key()] = value[perm_q].copy()
    return reordered
