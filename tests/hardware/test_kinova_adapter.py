"""KortexAnchorAdapter against a TEST DOUBLE of kortex_api's BaseCyclicClient (tests/hardware/fakes.py).

The double returns actuator positions in degrees in [0, 360), as Kortex does; the adapter must
return radians wrapped into joinjax's Gen3 joint ranges, and only ever read.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from joinjax.camera import Intrinsics
from joinjax.hardware import (
    KortexAnchorAdapter,
    MissingSDKError,
    RobotStateError,
    StretchBodyAdapter,
    degrees_to_joint_angles,
    observe_robots,
)
from joinjax.robots import jaco2, kinova_gen3, load_robot

from .fakes import FakeBaseCyclic, FakeStretchRobot, fake_kortex_modules
from .plans import Q_START


@pytest.fixture(scope="module")
def gen3():
    return load_robot("kinova_gen3")


def test_degrees_become_radians_in_the_joint_ranges(gen3):
    # Kortex reports [0, 360): joint_4 at 230 deg is -130 deg, joint_3 at 180 deg is -180 deg
    degrees = [0.0, 15.0, 180.0, 230.0, 359.0, 55.0, 90.0]
    adapter = KortexAnchorAdapter(base_cyclic=FakeBaseCyclic(degrees), robot=gen3)
    q = adapter.joint_angles()
    expected = np.radians([0.0, 15.0, -180.0, -130.0, -1.0, 55.0, 90.0])
    np.testing.assert_allclose(q, expected, atol=1e-12)
    assert np.all(q >= gen3.lower) and np.all(q <= gen3.upper)
    # the same arm pose as the model's home (joint_3 = pi there): same FK
    home_deg = np.degrees(kinova_gen3.HOME) % 360.0
    q_home = degrees_to_joint_angles(home_deg, gen3.lower, gen3.upper)
    p1, R1 = gen3.fk(q_home, "tcp")
    p2, R2 = gen3.fk(kinova_gen3.HOME, "tcp")
    np.testing.assert_allclose(np.asarray(p1), np.asarray(p2), atol=1e-9)
    np.testing.assert_allclose(np.asarray(R1), np.asarray(R2), atol=1e-9)


def test_reading_just_past_a_limit_is_clipped_and_far_past_is_an_error(gen3):
    lo, hi = gen3.lower, gen3.upper
    just_past = np.degrees(hi[1]) + 0.5  # joint_2 half a degree past the model's 2.24 rad
    q = degrees_to_joint_angles([0, just_past, 0, 0, 0, 0, 0], lo, hi)
    assert q[1] == pytest.approx(hi[1])
    with pytest.raises(RobotStateError, match="joint_2 reads -160.00 deg"):
        degrees_to_joint_angles([0, 200.0, 0, 0, 0, 0, 0], lo, hi)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.0, 359.999), min_size=7, max_size=7))
def test_wrapping_keeps_the_angle_and_lands_in_range(degrees):
    lower = np.array([-np.inf] * 7)
    upper = np.array([np.inf] * 7)
    q = degrees_to_joint_angles(degrees, lower, upper)
    assert np.all(q >= -math.pi) and np.all(q < math.pi)
    r = np.radians(degrees)
    np.testing.assert_allclose(np.cos(q), np.cos(r), atol=1e-12)
    np.testing.assert_allclose(np.sin(q), np.sin(r), atol=1e-12)


def test_adapter_only_reads(gen3):
    fake = FakeBaseCyclic([10.0] * 7)
    adapter = KortexAnchorAdapter(base_cyclic=fake, robot=gen3)
    adapter.joint_angles()
    adapter.joint_angles()
    assert fake.refreshes == 2  # and FakeBaseCyclic fails on any other attribute
    assert not any(hasattr(adapter, name) for name in ("move", "move_to", "set_joint_angles", "stop"))


def test_a_moving_anchor_is_not_read(gen3):
    # the anchor grasp is FK of the angles: a reading while the user moves the arm is refused
    fake = FakeBaseCyclic([10.0] * 7, velocities=[0.0, 0.0, 0.0, -12.5, 0.0, 0.0, 0.0])
    with pytest.raises(RobotStateError, match=r"moving \(joint_4 at 12.5 deg/s > 2.0 deg/s\)"):
        KortexAnchorAdapter(base_cyclic=fake, robot=gen3).joint_angles()
    fake = FakeBaseCyclic([10.0] * 7, velocities=[1.5] * 7)  # sensor noise of a still arm: read
    np.testing.assert_allclose(KortexAnchorAdapter(base_cyclic=fake, robot=gen3).joint_angles(), np.radians([10.0] * 7))
    fake = FakeBaseCyclic([10.0] * 7, velocities=[0.0, 0.0, 0.0, -12.5, 0.0, 0.0, 0.0])
    assert KortexAnchorAdapter(base_cyclic=fake, robot=gen3, max_speed=None).joint_angles().shape == (7,)


def test_an_anchor_in_fault_is_reported_not_cleared(gen3):
    fake = FakeBaseCyclic([10.0] * 7, active_state=4, fault_bank_a=0x20)  # Common.ArmState ARMSTATE_IN_FAULT
    with pytest.raises(RobotStateError, match="in fault.*0x20.*only reads"):
        KortexAnchorAdapter(base_cyclic=fake, robot=gen3).joint_angles()
    # and the adapter has no way to clear or stop the arm (FakeBaseCyclic fails on any other call)
    assert not any(hasattr(KortexAnchorAdapter, name) for name in ("ClearFaults", "ApplyEmergencyStop", "stop"))


def test_wrong_actuator_count_is_an_error(gen3):
    with pytest.raises(RobotStateError, match="6 actuators"):
        KortexAnchorAdapter(base_cyclic=FakeBaseCyclic([0.0] * 6), robot=gen3).joint_angles()


def test_connects_through_kortex_modules_and_closes(monkeypatch, gen3):
    log = []
    for name, mod in fake_kortex_modules([0.0, 15.0, 180.0, 230.0, 0.0, 55.0, 90.0], log).items():
        monkeypatch.setitem(sys.modules, name, mod)
    with KortexAnchorAdapter("10.0.0.7", username="user", password="pw", robot=gen3) as adapter:
        assert adapter.joint_angles()[3] == pytest.approx(math.radians(-130.0))
    assert log == [("router",), ("connect", "10.0.0.7", 10000), ("create_session", "user"), ("base_cyclic",),
                   ("close_session",), ("disconnect",)]  # fmt: skip


def test_missing_kortex_api_says_it_is_not_on_pypi(monkeypatch):
    for name in ("kortex_api", "kortex_api.autogen", "kortex_api.autogen.client_stubs",
                 "kortex_api.autogen.client_stubs.BaseCyclicClientRpc"):  # fmt: skip
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(MissingSDKError, match="not on PyPI.*Kinova's artifactory"):
        KortexAnchorAdapter("192.168.1.10")


# --------------------------------------------------------------------------- review s18: A10, B
@pytest.mark.parametrize("joint", [1, 3, 5, 7])  # the Gen3's continuous joints: no range test to catch NaN
@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_a_non_finite_position_of_a_continuous_joint_is_refused_naming_it(gen3, joint, bad):
    degrees = [10.0] * 7
    degrees[joint - 1] = bad
    with pytest.raises(RobotStateError, match=f"joint_{joint} position reads nan deg"):  # inf % 360 is nan too
        KortexAnchorAdapter(base_cyclic=FakeBaseCyclic(degrees), robot=gen3).joint_angles()
    with pytest.raises(RobotStateError, match=f"joint_{joint} reads"):
        degrees_to_joint_angles(degrees, gen3.lower, gen3.upper)


def test_a_nan_velocity_does_not_count_as_holding_still(gen3):
    fake = FakeBaseCyclic([10.0] * 7, velocities=[0.0, 0.0, float("nan"), 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(RobotStateError, match="joint_3 velocity reads nan deg/s: whether the arm holds still"):
        KortexAnchorAdapter(base_cyclic=fake, robot=gen3).joint_angles()
    # with max_speed=None the speed is not a criterion: the (finite) positions are read
    q = KortexAnchorAdapter(base_cyclic=fake, robot=gen3, max_speed=None).joint_angles()
    np.testing.assert_allclose(q, np.radians([10.0] * 7))


@pytest.mark.parametrize("count", [6, 8])
def test_a_reading_of_the_wrong_joint_count_is_refused(gen3, count):
    with pytest.raises(RobotStateError, match=rf"shape \({count},\); the model's joint ranges are for 7 joints"):
        degrees_to_joint_angles([10.0] * count, gen3.lower, gen3.upper)


def _kortex(monkeypatch, log, *, create_fails=False, close_fails=False):
    mods = fake_kortex_modules([10.0] * 7, log)
    base = mods["kortex_api.SessionManager"].SessionManager

    class SessionManager(base):
        def CreateSession(self, info):  # noqa: N802
            if create_fails:
                raise RuntimeError("test double: login refused")
            super().CreateSession(info)

        def CloseSession(self, options=None):  # noqa: N802
            if close_fails:
                raise RuntimeError("test double: session already gone")
            super().CloseSession(options)

    mods["kortex_api.SessionManager"].SessionManager = SessionManager
    for name, mod in mods.items():
        monkeypatch.setitem(sys.modules, name, mod)


def test_a_refused_login_still_disconnects(monkeypatch, gen3):
    log = []
    _kortex(monkeypatch, log, create_fails=True)
    with pytest.raises(RuntimeError, match="login refused"):
        KortexAnchorAdapter("10.0.0.7", robot=gen3)
    assert log == [("router",), ("connect", "10.0.0.7", 10000), ("disconnect",)]


def test_close_disconnects_even_when_closing_the_session_fails(monkeypatch, gen3):
    log = []
    _kortex(monkeypatch, log, close_fails=True)
    adapter = KortexAnchorAdapter("10.0.0.7", robot=gen3)
    with pytest.raises(RuntimeError, match="session already gone"):
        adapter.close()
    assert log[-1] == ("disconnect",)
    adapter.close()  # nothing left to close: no second disconnect, no error
    assert log.count(("disconnect",)) == 1


def test_observe_reads_an_anchor_of_six_joints_and_checks_a_declared_count(stretch):
    intr = Intrinsics(300.0, 300.0, 15.5, 11.5, 32, 24)
    camera = lambda: (np.zeros((24, 32, 3), np.uint8), np.full((24, 32), 1.5), intr)  # noqa: E731
    complement = StretchBodyAdapter(FakeStretchRobot(Q_START), camera=camera, kinematics=stretch)
    q_jaco = np.array([0.1, -0.2, 0.3, -0.4, 0.5, -0.6])  # the JACO2's 6 joints (Observation allows them)

    class Jaco2Anchor:
        joint_names = jaco2.JOINTS

        def joint_angles(self):
            return q_jaco

    obs = observe_robots(complement, Jaco2Anchor(), task="t", T_world_anchor_base=np.eye(4))
    np.testing.assert_array_equal(obs.q_anchor, q_jaco)

    class ShortGen3(Jaco2Anchor):  # declares 7 joints, reads 6
        joint_names = kinova_gen3.JOINTS

    with pytest.raises(RobotStateError, match=r"shape \(6,\); expected 7 \(joint_1"):
        observe_robots(complement, ShortGen3(), task="t", T_world_anchor_base=np.eye(4))
