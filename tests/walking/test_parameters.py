"""WalkingParameters defaults and validation."""

from dataclasses import replace

import numpy as np
import pytest

from walking.errors import ParameterError
from walking.parameters import WalkingParameters


def test_defaults_match_reference_figures():
    p = WalkingParameters()
    assert p.preview_samples == 320
    assert p.dt_s == 0.005 and p.preview_Q == 1.0 and p.preview_R == 1e-6
    assert p.single_support_s == 0.78 and p.double_support_s == 0.02
    assert p.com_height_m == pytest.approx(0.8077)
    assert np.isclose(p.omega_rad_s, np.sqrt(9.81 / 0.8077))
    alt = p.with_alternative_timing()
    assert (alt.single_support_s, alt.double_support_s) == (0.7, 0.1)


def test_right_sole_is_mirror_of_left():
    p = WalkingParameters()
    left, right = p.sole_polygon_m("left"), p.sole_polygon_m("right")
    assert left[:, 1].max() == pytest.approx(0.075) and left[:, 1].min() == pytest.approx(-0.056)
    assert right[:, 1].min() == pytest.approx(-0.075) and right[:, 1].max() == pytest.approx(0.056)
    with pytest.raises(ParameterError, match="valid: 'left', 'right'"):
        p.sole_polygon_m("middle")


@pytest.mark.parametrize(
    ("changes", "named"),
    [
        ({"double_support_s": 0.0}, "double_support_s"),
        ({"double_support_s": -0.02}, "double_support_s"),
        ({"single_support_s": 0.0}, "single_support_s"),
        ({"preview_horizon_s": 0.5}, "preview_horizon_s"),
        ({"single_support_s": 0.7812}, "single_support_s"),
        ({"initial_double_support_s": 0.01}, "initial_double_support_s"),
        ({"com_height_m": float("nan")}, "com_height_m"),
        ({"min_lateral_step_m": 0.2}, "min_lateral_step_m"),
        ({"max_yaw_step_rad": 2.0}, "max_yaw_step_rad"),
        ({"zmp_offset_m": (0.2, 0.0)}, "zmp_offset_m"),
        ({"sole_vertices_m": ((0.1, 0.1), (0.1, -0.1), (-0.1, -0.1), (-0.1, 0.1))}, "sole"),
        ({"clearance_m": -0.01}, "clearance_m"),
    ],
)
def test_invalid_parameters_raise_naming_them(changes, named):
    with pytest.raises(ParameterError, match=named):
        replace(WalkingParameters(), **changes)
