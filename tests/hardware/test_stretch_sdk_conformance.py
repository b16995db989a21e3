"""The Stretch test double and the adapter's SDK facts against the REAL stretch_body.

Runs only where stretch_body is importable (``pip install 'joinjax[stretch]'``; its pyrealsense2
needs the system libusb-1.0-0); ``pytest -m stretch_sdk`` selects these tests. No hardware: a
``Robot()`` is built, never started, from a fleet folder written from the SDK's own SE3
parameter template (``robot_params_SE3.configuration_params_template`` / ``user_params_template``).
Checked: the fake's method signatures and status keys are the SDK's, its limits are the SDK's
hard limits, joinjax's limit and gripper-pct formulas give what the SDK computes, and the
adapter's read paths on the unstarted robot say "not started" (not a KeyError, not "not homed").
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import os

import numpy as np
import pytest
import yaml

from joinjax.hardware import RobotNotReady, StretchBodyAdapter
from joinjax.hardware.stretch import (
    gripper_max_open_pct,
    gripper_pct_for_aperture,
    joint_state_from_status,
    missing_status,
    sdk_gripper_params,
    sdk_soft_limits,
)
from joinjax.robots import stretch3

from .fakes import GRIPPER_PARAMS, SDK_HARD_LIMITS, FakeStretchRobot

pytestmark = [
    pytest.mark.stretch_sdk,
    pytest.mark.skipif(importlib.util.find_spec("stretch_body") is None, reason="stretch_body is not installed"),
]
FLEET_ID = "stretch-se3-0000"


@pytest.fixture(scope="module")
def sdk(tmp_path_factory):
    """``(stretch_body.robot module, an unstarted Robot())`` on a fleet folder from the SE3 template."""
    template = importlib.import_module("stretch_body.robot_params_SE3")  # plain dicts, imports nothing else
    fleet = tmp_path_factory.mktemp("fleet")
    (fleet / FLEET_ID).mkdir()
    (fleet / FLEET_ID / "stretch_configuration_params.yaml").write_text(yaml.safe_dump(template.configuration_params_template))
    (fleet / FLEET_ID / "stretch_user_params.yaml").write_text(yaml.safe_dump(template.user_params_template))
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("HELLO_FLEET_PATH", str(fleet))
        mp.setenv("HELLO_FLEET_ID", FLEET_ID)
        try:
            robot_module = importlib.import_module("stretch_body.robot")
        except (ImportError, OSError) as exc:  # e.g. pyrealsense2 without libusb-1.0-0
            pytest.skip(f"stretch_body is installed but does not import: {exc}")
        yield robot_module, robot_module.Robot()


def _params(fn) -> list[tuple[str, object]]:
    return [(p.name, p.default) for p in inspect.signature(fn).parameters.values()]


def test_fake_methods_have_the_sdks_signatures(sdk):
    robot_module, robot = sdk
    from stretch_body.dynamixel_hello_XL430 import DynamixelHelloXL430

    fake = FakeStretchRobot()
    pairs = [
        (fake, robot, ("startup", "stop", "push_command", "wait_command", "get_status", "is_homed")),
        (fake.base, robot.base, ("translate_by", "rotate_by", "set_velocity")),
        (fake.lift, robot.lift, ("move_to",)),
        (fake.arm, robot.arm, ("move_to",)),
        (fake.end_of_arm, robot.end_of_arm, ("move_to", "get_joint")),
        (fake.head, robot.head, ("move_to", "get_joint")),
        (fake.end_of_arm.get_joint("wrist_yaw"), robot.end_of_arm.get_joint("wrist_yaw"), ("move_to",)),
    ]
    for fake_obj, real_obj, names in pairs:
        for name in names:
            fake_params, real_params = _params(getattr(fake_obj, name)), _params(getattr(real_obj, name))
            # same names and defaults, in order; the SDK may have more optional ones after ours
            assert fake_params == real_params[: len(fake_params)], f"{type(real_obj).__name__}.{name}"
    assert isinstance(robot.end_of_arm.get_joint("wrist_yaw"), DynamixelHelloXL430)
    assert sorted(fake.end_of_arm.joints) == sorted(robot.end_of_arm.joints)
    assert sorted(fake.head.joints) == sorted(robot.head.joints)


def test_fake_status_keys_are_the_sdks(sdk):
    _, robot = sdk
    real, fake = robot.get_status(), FakeStretchRobot().get_status()
    assert set(fake) <= set(real)
    for part in ("pimu", "base", "lift", "arm"):
        assert set(fake[part]) <= set(real[part]), part
    assert set(fake["lift"]["motor"]) <= set(real["lift"]["motor"])
    # a started robot's wrist / head entries are the motors' own status dicts
    for chain, joints in ((robot.end_of_arm, fake["end_of_arm"]), (robot.head, fake["head"])):
        for joint, keys in joints.items():
            assert set(keys) <= set(chain.get_joint(joint).status), joint
    # unstarted, the SDK's head / end_of_arm status is empty, as the fake's
    assert real["head"] == {} and real["end_of_arm"] == {}
    assert FakeStretchRobot(started=False).get_status()["head"] == {}


def test_fake_and_joinjax_limits_are_the_sdks_hard_limits(sdk):
    _, robot = sdk
    gripper = robot.end_of_arm.get_joint("stretch_gripper")
    real_hard = {device: tuple(robot.lift.soft_motion_limits["hard"]) if device == "lift" else None
                 for device in SDK_HARD_LIMITS}  # fmt: skip
    real_hard["arm"] = tuple(robot.arm.soft_motion_limits["hard"])
    for device in ("wrist_yaw", "wrist_pitch", "wrist_roll"):
        real_hard[device] = tuple(robot.end_of_arm.get_joint(device).soft_motion_limits["hard"])
    for device in ("head_pan", "head_tilt"):
        real_hard[device] = tuple(robot.head.get_joint(device).soft_motion_limits["hard"])
    real_hard["stretch_gripper"] = tuple(gripper.world_rad_to_pct(r) for r in gripper.soft_motion_limits["hard"])
    for device, (lo, hi) in SDK_HARD_LIMITS.items():
        np.testing.assert_allclose([lo, hi], real_hard[device], atol=1e-9, err_msg=device)

    from stretch_body.robot_params import RobotParams

    for params in (RobotParams.get_params()[1], stretch3.SE3_TEMPLATE_PARAMS):
        ours = stretch3.sdk_joint_limits(params)
        for joint, device in stretch3.SDK_DEVICES.items():
            np.testing.assert_allclose(ours[joint], real_hard[device], atol=1e-9, err_msg=joint)
    # the adapter's live reading of the SDK's limits
    for joint, (lo, hi) in sdk_soft_limits(robot).items():
        np.testing.assert_allclose([lo, hi], real_hard[stretch3.SDK_DEVICES[joint]], atol=1e-12, err_msg=joint)
    assert set(sdk_soft_limits(robot)) == set(stretch3.SDK_DEVICES)


def test_gripper_pct_formulas_are_the_sdks(sdk):
    _, robot = sdk
    gripper = robot.end_of_arm.get_joint("stretch_gripper")
    params = sdk_gripper_params(robot)
    for key, value in GRIPPER_PARAMS.items():  # the fake's and the template's calibration are the SDK's
        assert params[key] == value and stretch3.SE3_TEMPLATE_PARAMS["stretch_gripper"][key] == value, key
    assert gripper_max_open_pct(params) == pytest.approx(gripper.pct_max_open, abs=1e-9)
    for aperture in (0.0, 0.05, 0.10, 0.2):
        assert gripper_pct_for_aperture(aperture, params["gripper_conversion"]) == pytest.approx(
            gripper.gripper_conversion.aperture_to_robotis(aperture), abs=1e-9
        )
    for device in ("wrist_yaw", "head_tilt"):
        motor = robot.end_of_arm.get_joint(device) if device.startswith("wrist") else robot.head.get_joint(device)
        for ticks in (0, 1000, 4095):
            assert stretch3.dynamixel_ticks_to_rad(ticks, motor.params) == pytest.approx(motor.ticks_to_world_rad(ticks), abs=1e-12)


def test_adapter_read_paths_on_an_unstarted_robot_say_not_started(sdk):
    _, robot = sdk
    status = robot.get_status()
    assert "head.head_pan" in missing_status(status) and "end_of_arm.stretch_gripper" in missing_status(status)
    with pytest.raises(RobotNotReady, match="not started") as info:
        joint_state_from_status(status)
    assert info.value.reason == "not started"
    with pytest.raises(RobotNotReady, match="not started") as info:  # not "not homed", not a KeyError
        StretchBodyAdapter(robot)
    assert info.value.reason == "not started"
    assert not robot.is_homed()  # what the old adapter reported instead


def test_planner_limits_follow_this_robots_fleet_params(sdk):
    # with the fleet configured and stretch_body importable, the "sdk" source reads the robot's params
    assert os.environ.get("HELLO_FLEET_ID") == FLEET_ID
    params = stretch3.read_sdk_params()
    assert params is not None and params["head_tilt"]["range_t"] == [1775, 3150]
    import mujoco

    from joinjax.robots import assets_dir

    spec = mujoco.MjSpec.from_file(str(assets_dir() / "robots" / "stretch3.xml"))
    stretch3._edit(spec, joint_limits="sdk")
    model = spec.compile()
    assert model.joint("joint_head_tilt").range[1] == pytest.approx(SDK_HARD_LIMITS["head_tilt"][1])
    assert model.joint("joint_wrist_pitch").range[1] == pytest.approx(SDK_HARD_LIMITS["wrist_pitch"][1])
