"""TEST DOUBLES of the two robot SDKs (not the SDKs themselves; nothing here talks to hardware).

* `FakeStretchRobot`: a test double of ``stretch_body.robot.Robot`` with ``base`` / ``lift`` /
  ``arm`` / ``end_of_arm`` / ``head`` objects that record every call (``robot.calls``) and a
  status dict shaped like stretch_body's (``get_status()``). Queued motions take effect at
  ``push_command()``, except for joints listed in ``stuck`` (a jammed joint never arrives), and
  the call named by ``fail_on`` raises (a USB error mid-execution).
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


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, dt: float) -> None:
        self.now += dt


class _Part:
    def __init__(self, robot: FakeStretchRobot, name: str):
        self._robot, self._name = robot, name

    def _record(self, method: str, *args, **kwargs):
        call = f"{self._name}.{method}"
        self._robot._call(call, args, kwargs)


class _Base(_Part):
    def translate_by(self, x_m, v_m=None, a_m=None):
        self._record("translate_by", x_m, v_m=v_m)
        self._robot.pending.append(("translate", float(x_m)))

    def rotate_by(self, x_r, v_r=None, a_r=None):
        self._record("rotate_by", x_r, v_r=v_r)
        self._robot.pending.append(("rotate", float(x_r)))


class _Prismatic(_Part):
    def move_to(self, x_m, v_m=None, a_m=None):
        self._record("move_to", x_m, v_m=v_m)
        self._robot.pending.append((self._name, float(x_m)))


class _Dynamixels(_Part):
    def move_to(self, joint, x_r, v_r=None, a_r=None):
        if v_r is None:
            self._record("move_to", joint, x_r)
        else:
            self._record("move_to", joint, x_r, v_r=v_r)
        self._robot.pending.append((joint, float(x_r)))


@dataclass
class Call:
    name: str
    args: tuple
    kwargs: dict = field(default_factory=dict)


class FakeStretchRobot:
    """TEST DOUBLE of ``stretch_body.robot.Robot`` (see the module docstring)."""

    MOTION_CALLS = ("base.", "lift.", "arm.", "end_of_arm.", "head.", "push_command")

    def __init__(self, q=None, *, stuck=(), fail_on: str | None = None, clock: FakeClock | None = None,
                 homed: bool = True, started: bool = True):  # fmt: skip
        q = np.zeros(10) if q is None else np.asarray(q, dtype=np.float64)
        self.odom = [float(q[0]), float(q[1]), float(q[2])]
        self.joints = {
            "lift": q[3], "arm": q[4], "wrist_yaw": q[5], "wrist_pitch": q[6], "wrist_roll": q[7],
            "head_pan": q[8], "head_tilt": q[9], "stretch_gripper": 0.0,
        }  # fmt: skip
        self.calls: list[Call] = []
        self.pending: list = []
        self.stuck = set(stuck)
        self.jammed = False
        self.fail_on = fail_on
        self.clock = clock or FakeClock()
        self._homed = homed
        self.started = started
        self.base = _Base(self, "base")
        self.lift = _Prismatic(self, "lift")
        self.arm = _Prismatic(self, "arm")
        self.end_of_arm = _Dynamixels(self, "end_of_arm")
        self.head = _Dynamixels(self, "head")

    # ---- recording
    def _call(self, name, args=(), kwargs=None):
        self.calls.append(Call(name, tuple(args), dict(kwargs or {})))
        if self.fail_on is not None and name == self.fail_on:
            raise RuntimeError(f"test double: {name} failed (simulated USB error)")

    def motion_calls(self) -> list[Call]:
        return [c for c in self.calls if c.name.startswith(self.MOTION_CALLS)]

    # ---- the stretch_body Robot surface the adapter uses
    def startup(self):
        self._call("startup")
        self.started = True
        return True

    def is_homed(self):
        return self._homed

    def push_command(self):
        self._call("push_command")
        kinds = {"base" if kind in ("translate", "rotate") else kind for kind, _ in self.pending}
        self.jammed = bool(kinds & self.stuck)
        for kind, value in self.pending:
            if kind == "translate" and "base" not in self.stuck:
                x, y, th = self.odom
                self.odom = [x + value * math.cos(th), y + value * math.sin(th), th]
            elif kind == "rotate" and "base" not in self.stuck:
                self.odom[2] = (self.odom[2] + value + math.pi) % (2 * math.pi) - math.pi
            elif kind not in ("translate", "rotate") and kind not in self.stuck:
                self.joints[kind] = value
        self.pending.clear()

    def wait_command(self, timeout=15.0):
        self._call("wait_command", (), {"timeout": timeout})
        # a motion that cannot arrive blocks for the whole timeout, as the real call would
        self.clock.sleep(timeout if self.jammed else 0.1)
        return not self.jammed

    def get_status(self):
        j = self.joints
        x, y, th = self.odom
        return {
            "base": {"x": x, "y": y, "theta": th},
            "lift": {"pos": j["lift"]},
            "arm": {"pos": j["arm"]},
            "end_of_arm": {
                "wrist_yaw": {"pos": j["wrist_yaw"]}, "wrist_pitch": {"pos": j["wrist_pitch"]},
                "wrist_roll": {"pos": j["wrist_roll"]}, "stretch_gripper": {"pos_pct": j["stretch_gripper"]},
            },
            "head": {"head_pan": {"pos": j["head_pan"]}, "head_tilt": {"pos": j["head_tilt"]}},
        }  # fmt: skip

    def stop(self):
        self._call("stop")

    def q(self) -> np.ndarray:
        j = self.joints
        return np.array([*self.odom, j["lift"], j["arm"], j["wrist_yaw"], j["wrist_pitch"], j["wrist_roll"],
                         j["head_pan"], j["head_tilt"]])  # fmt: skip


# --------------------------------------------------------------------------- kortex
class _Actuator:
    def __init__(self, position: float):
        self.position = position


class _Feedback:
    def __init__(self, degrees):
        self.actuators = [_Actuator(float(d)) for d in degrees]


class FakeBaseCyclic:
    """TEST DOUBLE of kortex_api's ``BaseCyclicClient``: ``RefreshFeedback()`` only, in degrees."""

    def __init__(self, degrees, router=None):
        object.__setattr__(self, "degrees", list(degrees))
        object.__setattr__(self, "refreshes", 0)
        object.__setattr__(self, "router", router)

    def RefreshFeedback(self):  # noqa: N802 - the kortex_api name
        object.__setattr__(self, "refreshes", self.refreshes + 1)
        return _Feedback(self.degrees)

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
