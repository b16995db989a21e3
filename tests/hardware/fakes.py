"""TEST DOUBLES of the two robot SDKs (not the SDKs themselves; nothing here talks to hardware).

* `FakeStretchRobot`: a test double of ``stretch_body.robot.Robot`` that behaves like stretch_body
  0.7.31 where the adapter can tell (tests/hardware/test_stretch_sdk_conformance.py checks its
  signatures, status keys and limits against the real classes when the SDK is installed):

  - ``base`` / ``lift`` / ``arm`` (steppers) move at ``push_command()``; the ``end_of_arm`` and
    ``head`` Dynamixels move at once, at ``move_to``; an unknown joint name is a ``KeyError``;
  - targets are clipped, silently, to each device's ``soft_motion_limits['current']`` (the SE3
    template's hard limits, `SDK_HARD_LIMITS`; the gripper in pct, -100 to about 177.6);
  - commands are ignored, silently, when the robot is not started, not homed (lift / arm /
    wrist yaw / gripper), runstopped (``runstop = True``: ``status['pimu']['runstop_event']``),
    in collision stop in the commanded direction (``in_collision_stop``), or given NaN;
  - ``status['base']['theta']`` is in [0, 2 pi); an unstarted robot's ``head`` / ``end_of_arm``
    status dicts are empty;
  - ``stop()`` ends the session: later commands are ignored and the gripper, wrist yaw and head
    lose torque (``torque[name]`` False: ``disable_torque_on_stop``).

  Every call is recorded (``robot.calls``); joints in ``stuck`` never arrive (a jam), and the call
  named by ``fail_on`` raises (a USB error mid-execution).
* `FakeClock`: a fake monotonic clock; ``sleep`` and ``wait_command`` advance it.
* `FakeBaseCyclic`: a test double of kortex_api's ``BaseCyclicClient`` whose
  ``RefreshFeedback()`` returns actuator positions in DEGREES, as the real one does; touching any
  other attribute fails the test (the anchor adapter must only read).
* `fake_kortex_modules`: test-double ``kortex_api`` modules for ``sys.modules``.
"""

from __future__ import annotations

import math
import types
from dataclasses import dataclass, field

import numpy as np

#: stretch_body 0.7.31's hard limits with the SE3 template parameters (``soft_motion_limits
#: ['hard']`` of a ``Robot()`` built from them), in m / rad; the gripper in pct
SDK_HARD_LIMITS = {
    "lift": (0.0, 1.1), "arm": (0.0, 0.52),
    "wrist_yaw": (-1.4087056902083137, 4.561036209313307),
    "wrist_pitch": (-1.5707963267948966, 0.45099035163837853),
    "wrist_roll": (-2.9114955354069467, 2.9176314585584895),
    "head_pan": (-3.953068490381297, 1.9174759848570513),
    "head_tilt": (-1.6904468282499765, 0.41877675509278006),
    "stretch_gripper": (-100.0, 177.5846294602013),
}  # fmt: skip
#: the devices stretch_body homes (``req_calibration``) and those it relaxes on stop()
NEEDS_HOMING = ("lift", "arm", "wrist_yaw", "stretch_gripper")
TORQUE_OFF_ON_STOP = ("wrist_yaw", "stretch_gripper", "head_pan", "head_tilt")
#: the SG3 gripper's device params as in the SE3 template (the subset the adapter reads)
GRIPPER_PARAMS = {
    "range_t": [0, 9102], "zero_t": 3279, "gr": 1.0, "flip_encoder_polarity": 0,
    "gripper_conversion": {"finger_length_m": 0.171, "open_aperture_m": 0.09, "closed_aperture_m": 0.0,
                           "open_robotis": 70.0, "closed_robotis": 0.0},
}  # fmt: skip


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, dt: float) -> None:
        self.now += dt


def _soft_limits(lo, hi) -> dict:
    return {"collision": [None, None], "user": [None, None], "hard": [lo, hi], "current": [lo, hi]}


class _Device:
    """One joint's device: its status, soft motion limits and collision-stop flags."""

    def __init__(self, robot: FakeStretchRobot, name: str, pos: float):
        self._robot, self.name = robot, name
        self.soft_motion_limits = _soft_limits(*SDK_HARD_LIMITS[name])
        self.in_collision_stop = {"pos": False, "neg": False}
        self.pos = float(pos)
        self.params = dict(GRIPPER_PARAMS) if name == "stretch_gripper" else {}

    def _accepts(self, x) -> bool:
        """Whether stretch_body would act on a move to ``x`` (else it logs and does nothing)."""
        r = self._robot
        if not r.session or not r.started or x is None or math.isnan(x) or r.runstop:
            return False
        if self.name in NEEDS_HOMING and not r.homed:
            return False
        if self.in_collision_stop["pos"] and x > self.pos or self.in_collision_stop["neg"] and x < self.pos:
            return False
        return True

    def _clip(self, x: float) -> float:
        lo, hi = self.soft_motion_limits["current"]
        return min(max(lo, x), hi)


class _Motor(_Device):
    """A Dynamixel (wrist, gripper, head): moves at once."""

    def move_to(self, x_des, v_des=None, a_des=None):
        x = float(x_des)
        if not self._accepts(x):
            return
        if self.name in self._robot.stuck:
            self._robot.jam_next = True  # the next wait_command blocks: this joint never arrives
        else:
            self.pos = self._clip(x)

    def status(self) -> dict:
        if self.name == "stretch_gripper":  # pos in rad by StretchGripper.pct_to_world_rad
            ticks = (-self.pos - 100.0) * -(GRIPPER_PARAMS["zero_t"] - GRIPPER_PARAMS["range_t"][0]) / 100.0
            rad = (ticks - GRIPPER_PARAMS["zero_t"]) * 2 * math.pi / 4096
            return {"pos": rad, "pos_pct": self.pos, "vel": 0.0, "effort": 0.0}
        return {"pos": self.pos, "vel": 0.0, "effort": 0.0, "temp": 30.0}


class _Chain:
    """``end_of_arm`` / ``head``: Dynamixel chains addressed by joint name."""

    def __init__(self, robot: FakeStretchRobot, name: str, motors: dict[str, float]):
        self._robot, self._name = robot, name
        self.motors = {j: _Motor(robot, j, pos) for j, pos in motors.items()}
        self.joints = list(self.motors)

    def get_joint(self, joint_name):
        return self.motors[joint_name]

    def move_to(self, joint, x_r, v_r=None, a_r=None):
        self._robot._call(f"{self._name}.move_to", (joint, x_r), {} if v_r is None else {"v_r": v_r})
        self.motors[joint].move_to(x_r, v_r, a_r)  # KeyError for an unknown joint, as stretch_body

    def status(self) -> dict:
        if not self._robot.started:
            return {}
        return {j: m.status() for j, m in self.motors.items()}


class _Prismatic(_Device):
    """Lift / arm steppers: move at push_command."""

    def move_to(self, x_m, v_m=None, a_m=None):
        self._robot._call(f"{self.name}.move_to", (x_m,), {"v_m": v_m})
        x = float(x_m)
        if self._accepts(x):
            self._robot.pending.append((self.name, self._clip(x)))

    def status(self) -> dict:
        return {"pos": self.pos, "vel": 0.0, "force": 0.0, "motor": {"pos_calibrated": int(self._robot.homed)}}


class _Base:
    def __init__(self, robot: FakeStretchRobot):
        self._robot = robot

    def _accepts(self, x) -> bool:
        r = self._robot
        return r.session and r.started and not math.isnan(float(x))

    def translate_by(self, x_m, v_m=None, a_m=None):
        self._robot._call("base.translate_by", (x_m,), {"v_m": v_m})
        if self._accepts(x_m):
            self._robot.pending.append(("translate", float(x_m)))

    def rotate_by(self, x_r, v_r=None, a_r=None):
        self._robot._call("base.rotate_by", (x_r,), {"v_r": v_r})
        if self._accepts(x_r):
            self._robot.pending.append(("rotate", float(x_r)))

    def set_velocity(self, v_m, w_r, a=None):
        self._robot._call("base.set_velocity", (v_m, w_r))
        if self._accepts(v_m):
            self._robot.pending = [p for p in self._robot.pending if p[0] not in ("translate", "rotate")]


@dataclass
class Call:
    name: str
    args: tuple
    kwargs: dict = field(default_factory=dict)


class FakeStretchRobot:
    """TEST DOUBLE of ``stretch_body.robot.Robot`` (see the module docstring)."""

    MOTION_CALLS = ("base.", "lift.", "arm.", "end_of_arm.", "head.", "push_command")

    def __init__(self, q=None, *, stuck=(), fail_on: str | None = None, clock: FakeClock | None = None,
                 homed: bool = True, started: bool = True, gripper_pct: float = 0.0):  # fmt: skip
        q = np.zeros(10) if q is None else np.asarray(q, dtype=np.float64)
        self.odom = [float(q[0]), float(q[1]), float(q[2]) % (2 * math.pi)]
        self.calls: list[Call] = []
        self.pending: list = []
        self.stuck = set(stuck)
        self.jammed = False
        self.jam_next = False
        self.fail_on = fail_on
        self.clock = clock or FakeClock()
        self.homed = homed
        self.started = started
        self.session = True  # False after stop(): threads ended, ports closed
        self.runstop = False
        self.torque = {name: True for name in SDK_HARD_LIMITS}
        self.base = _Base(self)
        self.lift = _Prismatic(self, "lift", q[3])
        self.arm = _Prismatic(self, "arm", q[4])
        self.end_of_arm = _Chain(self, "end_of_arm", {"wrist_pitch": q[6], "wrist_roll": q[7], "wrist_yaw": q[5],
                                                      "stretch_gripper": gripper_pct})  # fmt: skip
        self.head = _Chain(self, "head", {"head_pan": q[8], "head_tilt": q[9]})

    # ---- recording
    def _call(self, name, args=(), kwargs=None):
        self.calls.append(Call(name, tuple(args), dict(kwargs or {})))
        if self.fail_on is not None and name == self.fail_on:
            raise RuntimeError(f"test double: {name} failed (simulated USB error)")

    def motion_calls(self) -> list[Call]:
        return [c for c in self.calls if c.name.startswith(self.MOTION_CALLS)]

    # ---- the stretch_body Robot surface the adapter uses
    def startup(self, start_non_dxl_thread=True, start_dxl_thread=True, start_sys_mon_thread=True):
        self._call("startup")
        self.started = True
        return True

    def is_homed(self):
        return self.started and self.homed

    def push_command(self):
        self._call("push_command")
        pending, self.pending = self.pending, []
        jam_dxl, self.jam_next = self.jam_next, False
        if not self.session or self.runstop:  # the steppers ignore commands while runstopped
            return
        kinds = {"base" if kind in ("translate", "rotate") else kind for kind, _ in pending}
        self.jammed = bool(kinds & self.stuck) or jam_dxl
        for kind, value in pending:
            if kind == "translate" and "base" not in self.stuck:
                x, y, th = self.odom
                self.odom = [x + value * math.cos(th), y + value * math.sin(th), th]
            elif kind == "rotate" and "base" not in self.stuck:
                self.odom[2] = (self.odom[2] + value) % (2 * math.pi)
            elif kind in ("lift", "arm") and kind not in self.stuck:
                getattr(self, kind).pos = value

    def wait_command(self, timeout=15.0, use_motion_generator=True):
        self._call("wait_command", (), {"timeout": timeout})
        # a motion that cannot arrive blocks for the whole timeout, as the real call would
        self.clock.sleep(timeout if self.jammed else 0.1)
        return not self.jammed

    def get_status(self):
        x, y, th = self.odom
        return {
            "pimu": {"runstop_event": self.runstop, "voltage": 12.0, "at_cliff": [False] * 4},
            "base": {"x": x, "y": y, "theta": th, "x_vel": 0.0, "theta_vel": 0.0},
            "lift": self.lift.status(),
            "arm": self.arm.status(),
            "end_of_arm": self.end_of_arm.status(),
            "head": self.head.status(),
        }

    def stop(self):
        self._call("stop")
        self.session = False
        for name in TORQUE_OFF_ON_STOP:
            self.torque[name] = False

    def q(self) -> np.ndarray:
        e, h = self.end_of_arm.motors, self.head.motors
        theta = (self.odom[2] + math.pi) % (2 * math.pi) - math.pi
        return np.array([self.odom[0], self.odom[1], theta, self.lift.pos, self.arm.pos, e["wrist_yaw"].pos,
                         e["wrist_pitch"].pos, e["wrist_roll"].pos, h["head_pan"].pos, h["head_tilt"].pos])  # fmt: skip

    @property
    def gripper_pct(self) -> float:
        return self.end_of_arm.motors["stretch_gripper"].pos


# --------------------------------------------------------------------------- kortex
class _Actuator:
    """BaseCyclic.ActuatorFeedback: position (deg, in [0, 360)), velocity (deg/s)."""

    def __init__(self, position: float, velocity: float = 0.0):
        self.position = position % 360.0
        self.velocity = velocity


class _BaseFeedback:
    """BaseCyclic.BaseFeedback: active_state (Common.ArmState; 7 = SERVOING_READY), fault_bank_a."""

    def __init__(self, active_state: int, fault_bank_a: int):
        self.active_state, self.fault_bank_a = active_state, fault_bank_a


class _Feedback:
    def __init__(self, degrees, velocities, active_state, fault_bank_a):
        self.actuators = [_Actuator(float(d), float(v)) for d, v in zip(degrees, velocities)]
        self.base = _BaseFeedback(active_state, fault_bank_a)


class FakeBaseCyclic:
    """TEST DOUBLE of kortex_api's ``BaseCyclicClient``: ``RefreshFeedback()`` only, positions in
    degrees in [0, 360), velocities in deg/s, the arm state in ``feedback.base.active_state``."""

    def __init__(self, degrees, router=None, *, velocities=None, active_state: int = 7, fault_bank_a: int = 0):
        object.__setattr__(self, "degrees", list(degrees))
        object.__setattr__(self, "velocities", list(velocities) if velocities is not None else [0.0] * len(degrees))
        object.__setattr__(self, "active_state", active_state)
        object.__setattr__(self, "fault_bank_a", fault_bank_a)
        object.__setattr__(self, "refreshes", 0)
        object.__setattr__(self, "router", router)

    def RefreshFeedback(self):  # noqa: N802 - the kortex_api name
        object.__setattr__(self, "refreshes", self.refreshes + 1)
        return _Feedback(self.degrees, self.velocities, self.active_state, self.fault_bank_a)

    def __getattr__(self, name):  # anything but RefreshFeedback: the adapter tried to do more than read
        raise AssertionError(f"the anchor adapter touched BaseCyclicClient.{name}: it must only read feedback")


def fake_kortex_modules(degrees, log: list) -> dict[str, types.ModuleType]:
    """TEST-DOUBLE ``kortex_api`` modules (for ``sys.modules``) recording connect / session calls in ``log``."""

    class TCPTransport:
        def connect(self, ip, port):
            log.append(("connect", ip, port))

        def disconnect(self):
            log.append(("disconnect",))

    class RouterClientSendOptions:
        timeout_ms = 0

    class RouterClient:
        basicErrorCallback = staticmethod(lambda exc: None)

        def __init__(self, transport, callback):
            log.append(("router",))

    class SessionManager:
        def __init__(self, router):
            pass

        def CreateSession(self, info):  # noqa: N802
            log.append(("create_session", info.username))

        def CloseSession(self, options=None):  # noqa: N802
            log.append(("close_session",))

    class CreateSessionInfo:
        username = password = ""
        session_inactivity_timeout = connection_inactivity_timeout = 0

    def BaseCyclicClient(router):  # noqa: N802
        log.append(("base_cyclic",))
        return FakeBaseCyclic(degrees, router)

    mods = {name: types.ModuleType(name) for name in (
        "kortex_api", "kortex_api.TCPTransport", "kortex_api.RouterClient", "kortex_api.SessionManager",
        "kortex_api.autogen", "kortex_api.autogen.messages", "kortex_api.autogen.messages.Session_pb2",
        "kortex_api.autogen.client_stubs", "kortex_api.autogen.client_stubs.BaseCyclicClientRpc",
    )}  # fmt: skip
    mods["kortex_api.TCPTransport"].TCPTransport = TCPTransport
    mods["kortex_api.RouterClient"].RouterClient = RouterClient
    mods["kortex_api.RouterClient"].RouterClientSendOptions = RouterClientSendOptions
    mods["kortex_api.SessionManager"].SessionManager = SessionManager
    mods["kortex_api.autogen.messages.Session_pb2"].CreateSessionInfo = CreateSessionInfo
    mods["kortex_api.autogen.messages"].Session_pb2 = mods["kortex_api.autogen.messages.Session_pb2"]
    mods["kortex_api.autogen.client_stubs.BaseCyclicClientRpc"].BaseCyclicClient = BaseCyclicClient
    for name, mod in mods.items():  # parents know their children, as after a real import
        if "." in name:
            parent, child = name.rsplit(".", 1)
            setattr(mods[parent], child, mod)
    return mods


# --------------------------------------------------------------------------- pyrealsense2
def fake_pyrealsense2(width: int = 8, height: int = 6) -> types.ModuleType:
    """A TEST-DOUBLE ``pyrealsense2`` module: a pipeline whose frames are a fixed colour image and a
    uint16 depth image of 1500 (x 0.001 m/unit = 1.5 m), with known colour intrinsics."""
    rs = types.ModuleType("pyrealsense2")
    rs.stream = types.SimpleNamespace(color="color", depth="depth")
    rs.format = types.SimpleNamespace(rgb8="rgb8", z16="z16")
    rs.enabled = []
    rgb = np.arange(height * width * 3, dtype=np.uint8).reshape(height, width, 3)
    depth = np.full((height, width), 1500, dtype=np.uint16)
    intr = types.SimpleNamespace(fx=300.0, fy=301.0, ppx=3.5, ppy=2.5, width=width, height=height)

    class Frame:
        def __init__(self, data):
            self.data = data
            self.profile = types.SimpleNamespace(
                as_video_stream_profile=lambda: types.SimpleNamespace(get_intrinsics=lambda: intr)
            )

        def __bool__(self):
            return True

        def get_data(self):
            return self.data

    class Frames:
        def get_color_frame(self):
            return Frame(rgb)

        def get_depth_frame(self):
            return Frame(depth)

    class config:  # noqa: N801 - the pyrealsense2 name
        def enable_stream(self, stream, w, h, fmt, fps):
            rs.enabled.append((stream, w, h, fmt, fps))

    class pipeline:  # noqa: N801
        def start(self, cfg):
            sensor = types.SimpleNamespace(get_depth_scale=lambda: 0.001)
            return types.SimpleNamespace(get_device=lambda: types.SimpleNamespace(first_depth_sensor=lambda: sensor))

        def wait_for_frames(self):
            return Frames()

        def stop(self):
            pass

    class align:  # noqa: N801
        def __init__(self, stream):
            assert stream == "color"  # depth is aligned to the colour image

        def process(self, frames):
            return frames

    rs.config, rs.pipeline, rs.align = config, pipeline, align
    return rs
