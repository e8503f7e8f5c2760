"""Joint renumbering keeps the mechanism: same frame poses under the index permutation."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robots.errors import RobotError
from robots.hrp2 import SOT_JOINT_ORDER, default_urdf_path
from robots.reorder import reorder_joints

TEXT = default_urdf_path().read_text()
PARSED = pin.buildModelFromXML(TEXT, pin.JointModelFreeFlyer())
REORDERED = reorder_joints(PARSED, ("root_joint", *SOT_JOINT_ORDER))


def _to_parsed(q_new: np.ndarray) -> np.ndarray:
    """Map a configuration of the reordered model onto the parsed one (revolute joints)."""
    q_old = q_new.copy()
    for joint_new in range(2, REORDERED.njoints):
        joint_old = PARSED.getJointId(REORDERED.names[joint_new])
        q_old[PARSED.idx_qs[joint_old]] = q_new[REORDERED.idx_qs[joint_new]]
    return q_old


def test_parser_order_differs_from_sot_order():
    """The reason the module exists: urdfdom sorts sibling joints by name."""
    assert list(PARSED.names)[2:] != list(SOT_JOINT_ORDER)
    assert list(REORDERED.names)[2:] == list(SOT_JOINT_ORDER)


def test_limits_and_inertias_follow_their_joint():
    for joint_new in range(1, REORDERED.njoints):
        joint_old = PARSED.getJointId(REORDERED.names[joint_new])
        qn, qo = REORDERED.idx_qs[joint_new], PARSED.idx_qs[joint_old]
        vn, vo = REORDERED.idx_vs[joint_new], PARSED.idx_vs[joint_old]
        nq, nv = REORDERED.nqs[joint_new], REORDERED.nvs[joint_new]
        assert REORDERED.lowerPositionLimit[qn : qn + nq] == pytest.approx(
            PARSED.lowerPositionLimit[qo : qo + nq]
        )
        assert REORDERED.velocityLimit[vn : vn + nv] == pytest.approx(
            PARSED.velocityLimit[vo : vo + nv]
        )
        assert REORDERED.inertias[joint_new].mass == pytest.approx(PARSED.inertias[joint_old].mass)
    assert [f.name for f in REORDERED.frames] == [f.name for f in PARSED.frames]


@settings(max_examples=25, deadline=None)
@given(st.integers(min_value=0, max_value=2**32 - 1))
def test_same_frame_poses_and_com(seed):
    rng = np.random.default_rng(seed)
    quaternion = rng.normal(size=4)
    q_new = np.concatenate(
        [rng.uniform(-1.0, 1.0, 3), quaternion / np.linalg.norm(quaternion), rng.uniform(-1, 1, 30)]
    )
    q_old = _to_parsed(q_new)
    data_new, data_old = REORDERED.createData(), PARSED.createData()
    pin.framesForwardKinematics(REORDERED, data_new, q_new)
    pin.framesForwardKinematics(PARSED, data_old, q_old)
    for index in range(REORDERED.nframes):
        assert np.allclose(data_new.oMf[index].homogeneous, data_old.oMf[index].homogeneous)
    com_new = pin.centerOfMass(REORDERED, data_new, q_new)
    com_old = pin.centerOfMass(PARSED, data_old, q_old)
    assert com_new == pytest.approx(com_old, abs=1e-12)


def test_rejects_incomplete_order():
    with pytest.raises(RobotError, match="missing"):
        reorder_joints(PARSED, ("root_joint", *SOT_JOINT_ORDER[:-1]))


def test_rejects_non_depth_first_order():
    order = list(SOT_JOINT_ORDER)
    order[1], order[6] = order[6], order[1]  # interleave the two legs
    with pytest.raises(RobotError, match="not depth-first"):
        reorder_joints(PARSED, ("root_joint", *order))
