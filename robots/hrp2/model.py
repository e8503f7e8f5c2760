"""Build the HRP-2 pinocchio model from URDF text, joints in Stack-of-Tasks order."""

from __future__ import annotations

import pinocchio as pin

from robots.reorder import reorder_joints

#: Actuated joints in Stack-of-Tasks order: ``model.names[2:]`` equals this tuple.
SOT_JOINT_ORDER: tuple[str, ...] = tuple(
    f"{chain}_JOINT{i}"
    for chain, count in (
        ("RLEG", 6),
        ("LLEG", 6),
        ("CHEST", 2),
        ("HEAD", 2),
        ("RARM", 7),
        ("LARM", 7),
    )
    for i in range(count)
)
#: Name pinocchio gives the free-flyer root joint.
ROOT_JOINT: str = "root_joint"


def build_model(urdf_text: str) -> pin.Model:
    """Parse HRP-2 URDF text into a free-flyer model with joints in SoT order.

    Args:
        urdf_text: URDF document.

    Returns:
        Model with ``nq = 37``, ``nv = 36`` and ``names[2:] == SOT_JOINT_ORDER``.

    Raises:
        ValueError, RuntimeError: From pinocchio if the text is not a valid URDF.
        robots.errors.RobotError: If the joints are not exactly those of HRP-2.
    """
    parsed = pin.buildModelFromXML(urdf_text, pin.JointModelFreeFlyer())
    return reorder_joints(parsed, (ROOT_JOINT, *SOT_JOINT_ORDER))


def build_geometry(model: pin.Model, urdf_text: str, kind: pin.GeometryType) -> pin.GeometryModel:
    """Parse the visual or collision geometry of HRP-2 URDF text onto ``model``.

    Args:
        model: Model returned by :func:`build_model` for the same text.
        urdf_text: URDF document.
        kind: ``pin.GeometryType.VISUAL`` or ``pin.GeometryType.COLLISION``.

    Returns:
        Geometry model (primitive shapes, colours from the URDF materials).
    """
    return pin.buildGeomFromUrdfString(model, urdf_text, kind)
