"""The Stretch 3's joint limits: the URDF's ranges narrowed to what stretch_body reaches.

The SDK clips a target outside its range silently; a planner using the wider URDF ranges would
pick configurations the robot never reaches (and the adapter would wait for them until its
timeout). The SDK's ranges are recomputed here in closed form from the SE3 template's encoder
ticks (theta = s (ticks - zero_t) 2 pi / 4096 / gr), independently of joinjax's helper.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from joinjax.robots import load_robot, stretch3


def _template_range(range_t, zero_t, gr, flip):
    s = -1.0 if flip else 1.0
    ends = [s * (t - zero_t) * 2 * math.pi / 4096 / gr for t in range_t]
    return min(ends), max(ends)


#: stretch_body 0.7.31 robot_params_SE3: (range_t, zero_t, gr, flip_encoder_polarity)
TEMPLATE_TICKS = {
    "joint_wrist_yaw": ([0, 9340], 7136, 2.4, 1),
    "joint_wrist_pitch": ([730, 2048], 1024, 1.0, 1),
    "joint_wrist_roll": ([150, 3950], 2048, 1.0, 0),
    "joint_head_pan": ([0, 3827], 1250, 1.0, 1),
    "joint_head_tilt": ([1775, 3150], 2048, 1.0, 1),
}


def test_template_limits_are_the_sdks_tick_ranges():
    ours = stretch3.sdk_joint_limits(stretch3.SE3_TEMPLATE_PARAMS)
    for joint, ticks in TEMPLATE_TICKS.items():
        np.testing.assert_allclose(ours[joint], _template_range(*ticks), atol=1e-12, err_msg=joint)
    assert ours["joint_lift"] == (0.0, 1.1) and ours["joint_arm"] == (0.0, 0.52)
    assert ours["joint_wrist_pitch"][1] == pytest.approx(294 * 2 * math.pi / 4096)  # 0.451 rad, not the URDF's 0.56


def test_load_robot_narrows_the_urdf_ranges_to_the_sdks(monkeypatch):
    monkeypatch.delenv("HELLO_FLEET_PATH", raising=False)  # no robot here: the SE3 template
    urdf = load_robot("stretch3", joint_limits="urdf")
    narrowed = load_robot("stretch3", joint_limits="template")
    sdk = {j: _template_range(*t) for j, t in TEMPLATE_TICKS.items()} | {"joint_lift": (0.0, 1.1), "joint_arm": (0.0, 0.52)}
    for i, joint in enumerate(urdf.joint_names):
        lo, hi = sdk.get(joint, (-np.inf, np.inf))
        assert narrowed.lower[i] == pytest.approx(max(urdf.lower[i], lo)), joint
        assert narrowed.upper[i] == pytest.approx(min(urdf.upper[i], hi)), joint
    # what the issue found the URDF allows and the SDK does not
    idx = narrowed.joint_index
    assert narrowed.upper[idx("joint_wrist_pitch")] < 0.46 < urdf.upper[idx("joint_wrist_pitch")]
    assert narrowed.upper[idx("joint_head_tilt")] < 0.42 < urdf.upper[idx("joint_head_tilt")]
    assert narrowed.lower[idx("joint_wrist_yaw")] > -1.41 > urdf.lower[idx("joint_wrist_yaw")]
    assert -2.92 < narrowed.lower[idx("joint_wrist_roll")] and narrowed.upper[idx("joint_wrist_roll")] < 2.92
    # the default is the SDK's where present, else the template: the same here
    default = load_robot("stretch3")
    np.testing.assert_array_equal(default.lower, narrowed.lower)
    np.testing.assert_array_equal(default.upper, narrowed.upper)
    # the named configurations stay reachable
    for q in (stretch3.HOME, stretch3.stowed(stretch3.HOME)):
        assert bool(default.within_limits(np.asarray(q)))


def test_narrow_limits_gives_readers_of_the_mjcf_the_same_ranges():
    urdf, robot = load_robot("stretch3", joint_limits="urdf"), load_robot("stretch3")
    lower, upper = stretch3.narrow_limits(urdf.joint_names, urdf.lower, urdf.upper)
    np.testing.assert_array_equal(lower, robot.lower)
    np.testing.assert_array_equal(upper, robot.upper)
    lower, upper = stretch3.narrow_limits(urdf.joint_names, urdf.lower, urdf.upper, joint_limits="urdf")
    np.testing.assert_array_equal(lower, urdf.lower)


def test_sdk_params_are_read_only_from_a_configured_fleet(monkeypatch, tmp_path):
    monkeypatch.delenv("HELLO_FLEET_PATH", raising=False)
    monkeypatch.delenv("HELLO_FLEET_ID", raising=False)
    assert stretch3.read_sdk_params() is None
    # a fleet folder without its YAML files: None (stretch_body itself would sys.exit here)
    monkeypatch.setenv("HELLO_FLEET_PATH", str(tmp_path))
    monkeypatch.setenv("HELLO_FLEET_ID", "stretch-se3-9999")
    (tmp_path / "stretch-se3-9999").mkdir()
    assert stretch3.read_sdk_params() is None


def test_disjoint_ranges_and_unknown_sources_are_errors():
    with pytest.raises(ValueError, match="joint_lift.*do not overlap"):
        stretch3.planner_limits({"joint_lift": (0.0, 1.1)}, {"joint_lift": (1.2, 1.5)})
    with pytest.raises(ValueError, match="joint_limits must be one of"):
        load_robot("stretch3", joint_limits="sdk-please")
    with pytest.raises(KeyError, match="no 'wrist_yaw' entry"):
        stretch3.sdk_joint_limits({k: v for k, v in stretch3.SE3_TEMPLATE_PARAMS.items() if k != "wrist_yaw"})
