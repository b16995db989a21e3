"""`KortexAnchorAdapter`: READ the Kinova Gen3 anchor's joint angles through Kinova's ``kortex_api``.

The anchor is the user's own arm: joinjax never moves it. This adapter opens a session, reads the
BaseCyclic feedback (``BaseCyclicClient.RefreshFeedback()``; Kinova documents
``feedback.actuators[i].position`` as joint i+1's angle in DEGREES, reported in [0, 360), and
``.velocity`` in degrees per second) and converts it to radians wrapped into the joint ranges of
joinjax's Gen3 model (`degrees_to_joint_angles`). It sends no command, ever.

Reviewed against Kinova's kortex_api documentation (Kinova-kortex2_Gen3_G3L, api_python/doc):

* Units: BaseCyclic positions deg, velocities deg/s; ``CreateSessionInfo``'s two timeouts in
  milliseconds (``connection_inactivity_timeout`` is how long before the arm stops movements
  initiated from this session: none here).
* The anchor grasp is FK of the joint angles, so a reading is only taken while the arm holds
  still: a joint faster than ``max_speed`` (deg/s) is a `RobotStateError` (the user is moving the
  arm), and so is an arm reporting ``ARMSTATE_IN_FAULT`` in ``feedback.base.active_state``
  (its brakes hold, but its state is the user's controller's to clear, not joinjax's).
* Moving and stopping: Kinova's pattern for motion is an action (``Base.ExecuteAction``) and a
  wait for its ``ACTION_END`` / ``ACTION_ABORT`` through ``OnNotificationActionTopic``;
  ``StopAction`` ends the current action, ``ApplyEmergencyStop`` stops all movement and leaves the
  arm faulted until ``ClearFaults``. joinjax calls none of them on the anchor: stopping the user's
  arm from here would fault their assistive device while it holds the object; the anchor's safety
  stays with the user's controller. An adapter that ever moves the Gen3 must use that pattern
  (and StopAction on errors, ApplyEmergencyStop only for emergencies).

``kortex_api`` is not on PyPI: it is a wheel (``kortex_api-<version>-py3-none-any.whl``)
distributed through Kinova's artifactory; download it and ``pip install`` the file. It is
imported only when an adapter connects (not when a test double of the client is passed in).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from joinjax.hardware.base import GEN3_JOINTS, wrap_angle
from joinjax.hardware.errors import MissingSDKError, RobotStateError

__all__ = ["KortexAnchorAdapter", "degrees_to_joint_angles", "wrap_to_ranges", "import_kortex_api", "INSTALL_KORTEX"]

INSTALL_KORTEX = (
    "kortex_api is not on PyPI: download Kinova's kortex_api wheel (kortex_api-<version>-py3-none-any.whl) "
    "from Kinova's artifactory and pip install that file"
)
TCP_PORT = 10000
#: Kinova's Common.ArmState value for an arm in fault
ARMSTATE_IN_FAULT = 4
#: default largest joint speed (deg/s) at which the anchor counts as holding still
MAX_HOLD_SPEED_DEG_S = 2.0
#: how far (rad) a reading may lie outside the model's joint range and still be clipped into it
RANGE_SLACK = 0.02


def import_kortex_api() -> dict[str, Any]:
    """The kortex_api classes the adapter uses, or a `MissingSDKError` saying how to install it."""
    try:
        from kortex_api.autogen.client_stubs.BaseCyclicClientRpc import BaseCyclicClient
        from kortex_api.autogen.messages import Session_pb2
        from kortex_api.RouterClient import RouterClient, RouterClientSendOptions
        from kortex_api.SessionManager import SessionManager
        from kortex_api.TCPTransport import TCPTransport
    except ImportError as exc:
        raise MissingSDKError(f"KortexAnchorAdapter needs kortex_api ({exc}); {INSTALL_KORTEX}") from exc
    return {
        "BaseCyclicClient": BaseCyclicClient, "Session_pb2": Session_pb2, "RouterClient": RouterClient,
        "RouterClientSendOptions": RouterClientSendOptions, "SessionManager": SessionManager, "TCPTransport": TCPTransport,
    }  # fmt: skip


def degrees_to_joint_angles(degrees: Sequence[float], lower: Sequence[float], upper: Sequence[float]) -> np.ndarray:
    """Kortex joint angles (deg) -> radians in the model's joint ranges: q = deg * pi / 180, then
    `wrap_to_ranges` (which refuses a reading of the wrong length or a non-finite one)."""
    degrees = np.asarray(degrees)
    if degrees.dtype.kind not in "iuf":
        raise RobotStateError(f"anchor joint reading {degrees!r:.80} is not numbers (degrees)")
    return wrap_to_ranges(np.radians(degrees.astype(np.float64)), lower, upper)


def wrap_to_ranges(q: Sequence[float], lower: Sequence[float], upper: Sequence[float]) -> np.ndarray:
    """Revolute joint angles (rad) -> the representative (modulo 2 pi) in each joint's range.

    q wrapped into [-pi, pi); for a limited joint the representative q + 2 pi k inside
    [lower, upper] nearest 0 is taken (clipped when within `RANGE_SLACK` outside). Unlimited
    joints (+-inf) stay in [-pi, pi). A reading no representative of which lies in its range
    raises `RobotStateError` naming the joint: the model and the arm disagree. So does a
    non-finite reading (NaN has no representative, limited joint or not) and a reading whose
    length is not the number of joint ranges (a 6-joint reading for a 7-joint model).
    """
    lower, upper = np.asarray(lower, dtype=np.float64).reshape(-1), np.asarray(upper, dtype=np.float64).reshape(-1)
    q = np.asarray(q, dtype=np.float64)
    if lower.shape != upper.shape or q.shape != lower.shape:
        raise RobotStateError(
            f"anchor joint reading has shape {q.shape}; the model's joint ranges are for {lower.size} joints "
            f"(lower {lower.shape}, upper {upper.shape}): check the arm against joinjax's model"
        )
    bad = np.flatnonzero(~np.isfinite(q))
    if bad.size:
        raise RobotStateError(
            f"anchor joint_{bad[0] + 1} reads {q[bad[0]]} rad: not a finite angle; check the arm's feedback"
        )
    q = wrap_angle(q)
    out = q.copy()
    for i, value in enumerate(q):
        lo, hi = lower[i], upper[i]
        if not (np.isfinite(lo) or np.isfinite(hi)):
            continue
        candidates = value + 2 * np.pi * np.arange(-2, 3)
        inside = candidates[(candidates >= lo - RANGE_SLACK) & (candidates <= hi + RANGE_SLACK)]
        if inside.size == 0:
            raise RobotStateError(
                f"anchor joint_{i + 1} reads {np.degrees(value):.2f} deg ({value:.4f} rad), outside the model's range "
                f"[{lo:.4f}, {hi:.4f}] rad: check the arm against joinjax's Gen3 model"
            )
        out[i] = np.clip(inside[np.argmin(np.abs(inside))], lo, hi)
    return out


class KortexAnchorAdapter:
    """`AnchorRobot` over kortex_api, read-only.

    Args:
        ip, port, username, password: the arm's address and credentials (Kinova's defaults
            192.168.1.10, TCP port 10000, admin / admin).
        base_cyclic: an already made ``BaseCyclicClient`` (or a test double with
            ``RefreshFeedback()``); when given nothing is imported and no session is opened.
        robot: the joinjax Gen3 model whose joint ranges the angles are wrapped into (default
            ``load_robot("kinova_gen3")``).
        max_speed: largest joint speed (deg/s) at which a reading is accepted (the arm holds
            still); ``None`` accepts any.

    Use as a context manager (or call `close`) to end the session.
    """

    def __init__(
        self, ip: str = "192.168.1.10", *, port: int = TCP_PORT, username: str = "admin", password: str = "admin",
        base_cyclic: Any = None, robot=None, session_timeout_ms: int = 60000,
        max_speed: float | None = MAX_HOLD_SPEED_DEG_S,
    ):
        if max_speed is not None and not max_speed > 0:
            raise ValueError(f"max_speed must be > 0 deg/s or None, got {max_speed}")
        self.max_speed = max_speed
        self._transport = self._session = None
        if base_cyclic is None:
            kortex = import_kortex_api()
            self._send_options = kortex["RouterClientSendOptions"]
            transport = kortex["TCPTransport"]()
            router = kortex["RouterClient"](transport, kortex["RouterClient"].basicErrorCallback)
            transport.connect(ip, port)
            self._transport = transport
            try:  # a failure from here on (a refused login) must not leave the connection open
                info = kortex["Session_pb2"].CreateSessionInfo()
                info.username, info.password = username, password
                info.session_inactivity_timeout = int(session_timeout_ms)
                info.connection_inactivity_timeout = 2000
                session = kortex["SessionManager"](router)
                session.CreateSession(info)
                self._session = session
                base_cyclic = kortex["BaseCyclicClient"](router)
            except BaseException as exc:
                try:
                    self.close()
                except Exception as close_exc:  # noqa: BLE001 - the original error must propagate
                    exc.add_note(f"closing the connection failed too: {type(close_exc).__name__}: {close_exc}")
                raise
        if not hasattr(base_cyclic, "RefreshFeedback"):
            raise TypeError(f"base_cyclic {type(base_cyclic).__name__} has no RefreshFeedback(): not a BaseCyclicClient")
        self.base_cyclic = base_cyclic
        if robot is None:
            from joinjax.robots import load_robot

            robot = load_robot("kinova_gen3")
        self.lower, self.upper = np.asarray(robot.lower), np.asarray(robot.upper)
        self.joint_names = GEN3_JOINTS

    def joint_degrees(self) -> np.ndarray:
        """The 7 raw actuator positions (deg) of one BaseCyclic feedback, checked: 7 actuators,
        the arm not in fault, every velocity finite and none faster than ``max_speed`` (deg/s),
        every position finite (else `RobotStateError` naming the joint)."""
        feedback = self.base_cyclic.RefreshFeedback()
        actuators = feedback.actuators
        if len(actuators) != len(GEN3_JOINTS):
            raise RobotStateError(
                f"Kortex feedback has {len(actuators)} actuators; the Gen3 anchor model has {len(GEN3_JOINTS)}"
            )
        base = getattr(feedback, "base", None)
        if base is not None and int(getattr(base, "active_state", 0)) == ARMSTATE_IN_FAULT:
            raise RobotStateError(
                f"the anchor arm is in fault (feedback.base.active_state = ARMSTATE_IN_FAULT, fault_bank_a = "
                f"{int(getattr(base, 'fault_bank_a', 0)):#x}): clear it from the arm's own controller; joinjax only reads it"
            )
        if self.max_speed is not None:
            speeds = np.array([abs(float(getattr(actuators[i], "velocity", 0.0))) for i in range(len(GEN3_JOINTS))])
            bad = np.flatnonzero(~np.isfinite(speeds))  # NaN > max_speed is False: it would pass as still
            if bad.size:
                raise RobotStateError(
                    f"the anchor arm's joint_{bad[0] + 1} velocity reads {speeds[bad[0]]} deg/s: whether the arm "
                    "holds still cannot be told, and the anchor grasp is read by FK only while it does"
                )
            fast = int(np.argmax(speeds))
            if speeds[fast] > self.max_speed:
                raise RobotStateError(
                    f"the anchor arm is moving (joint_{fast + 1} at {speeds[fast]:.1f} deg/s > {self.max_speed:.1f} deg/s): "
                    "the anchor grasp is read by FK and must be held still; wait until the arm stops"
                )
        degrees = np.array([float(actuators[i].position) for i in range(len(GEN3_JOINTS))])
        bad = np.flatnonzero(~np.isfinite(degrees))
        if bad.size:
            raise RobotStateError(
                f"the anchor arm's joint_{bad[0] + 1} position reads {degrees[bad[0]]} deg: not a finite angle; "
                "check the arm's feedback"
            )
        return degrees

    def joint_angles(self) -> np.ndarray:
        """joint_1..joint_7 in rad, wrapped into the model's joint ranges."""
        return degrees_to_joint_angles(self.joint_degrees(), self.lower, self.upper)

    def close(self) -> None:
        """Close the session and the connection (when this adapter opened them). The connection
        is closed even when closing the session fails (that error is raised afterwards)."""
        session, self._session = self._session, None
        try:
            if session is not None:
                options = self._send_options()
                options.timeout_ms = 1000
                session.CloseSession(options)
        finally:
            transport, self._transport = self._transport, None
            if transport is not None:
                transport.disconnect()

    def __enter__(self) -> KortexAnchorAdapter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
