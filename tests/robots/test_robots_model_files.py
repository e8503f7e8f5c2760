"""HRP-2 model file: shipped URDF is current; missing or invalid files raise ModelFileError."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import robots.hrp2
from robots.errors import ModelFileError
from robots.hrp2 import default_urdf_path
from robots.hrp2.description import camera_rpy, hrp2_description
from robots.hrp2.generate import generate_urdf_text, main


def test_shipped_urdf_is_up_to_date():
    assert default_urdf_path().read_text() == generate_urdf_text()


def test_generate_check_mode(tmp_path, capsys):
    stale = tmp_path / "hrp2.urdf"
    stale.write_text("<robot/>")
    assert main(["--check", "--output", str(stale)]) == 1
    assert main(["--output", str(stale)]) == 0
    assert main(["--check", "--output", str(stale)]) == 0
    assert "up to date" in capsys.readouterr().out


def test_load_from_explicit_path_matches_default(tmp_path):
    copy = tmp_path / "copy.urdf"
    copy.write_text(default_urdf_path().read_text())
    robot = robots.hrp2.load(copy)
    assert robot.model.nq == 37
    assert robot.half_sitting() == pytest.approx(robots.hrp2.load().half_sitting())


def test_missing_file_names_the_path(tmp_path):
    missing = tmp_path / "nowhere" / "hrp2.urdf"
    with pytest.raises(ModelFileError) as info:
        robots.hrp2.load(missing)
    assert str(missing) in str(info.value) and "does not exist" in str(info.value)


@pytest.mark.parametrize(
    ("content", "problem"),
    [
        ("this is not xml <", "not well-formed XML"),
        ("<sdf version='1.6'/>", "root element is <sdf>"),
        ("<robot name='r'><link name='a'/><joint name='j'/></robot>", "rejected by pinocchio"),
    ],
)
def test_invalid_file_names_path_and_problem(tmp_path, content, problem):
    path = tmp_path / "bad.urdf"
    path.write_text(content)
    with pytest.raises(ModelFileError) as info:
        robots.hrp2.load(path)
    assert str(path) in str(info.value)
    assert problem in str(info.value)


def test_urdf_of_another_robot_is_rejected(tmp_path):
    text = default_urdf_path().read_text().replace('"LARM_JOINT6"', '"LHAND_JOINT"')
    path = tmp_path / "renamed.urdf"
    path.write_text(text)
    with pytest.raises(ModelFileError) as info:
        robots.hrp2.load(path)
    assert str(path) in str(info.value) and "LARM_JOINT6" in str(info.value)


def test_urdf_without_frames_is_rejected(tmp_path):
    text = default_urdf_path().read_text().replace('"left_sole"', '"left_foot_plate"')
    path = tmp_path / "noframe.urdf"
    path.write_text(text)
    with pytest.raises(ModelFileError, match="left_sole"):
        robots.hrp2.load(path)


def test_description_inertias_are_physical():
    description = hrp2_description()
    inertials = [description.root_inertial] + [j.inertial for j in description.joints]
    assert sum(i.mass for i in inertials) == pytest.approx(58.0)
    for inertial in inertials:
        ixx, iyy, izz = inertial.inertia_diagonal()
        assert min(ixx, iyy, izz) > 0.0
        assert ixx + iyy >= izz and iyy + izz >= ixx and ixx + izz >= iyy


def test_camera_rotation_is_optical():
    roll, pitch, yaw = camera_rpy(0.0)
    cr, sr, cp, sp, cy, sy = (np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch),
                              np.cos(yaw), np.sin(yaw))  # fmt: skip
    rotation = (
        np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
        @ np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
        @ np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    )
    expected = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    assert rotation == pytest.approx(expected, abs=1e-12)


def test_package_data_lists_urdf():
    assert Path(robots.hrp2.__file__).with_name("hrp2.urdf").is_file()
    assert Path(robots.hrp2.__file__).with_name("README.md").is_file()
