"""Typed errors of the robot adapters. Each message names what was refused and the valid range."""

from __future__ import annotations

from joinjax.errors import JoinError

__all__ = [
    "SafetyError", "MotionTimeout", "MissingSDKError", "RobotStateError", "RobotNotReady", "PlanExecutionError",
]


class SafetyError(JoinError, ValueError):
    """A command outside the joint limits, the velocity caps, the base workspace or the time budget.

    Raised BEFORE anything is sent to the robot. Attributes: ``quantity`` (joint name, ``"base"``,
    ``"timeout"``...), ``value`` and ``limit`` (the bound it broke; ``None`` when not a number).
    """

    def __init__(self, message: str, *, quantity: str, value=None, limit=None):
        self.quantity = quantity
        self.value = value
        self.limit = limit
        super().__init__(message)

    @property
    def joint(self) -> str:  # the name the brief and the tests use
        return self.quantity

    def __reduce__(self):
        return (_rebuild_safety, (str(self), self.quantity, self.value, self.limit))


def _rebuild_safety(message, quantity, value, limit):
    return SafetyError(message, quantity=quantity, value=value, limit=limit)


class MotionTimeout(JoinError, TimeoutError):
    """A motion that did not reach its target within its timeout; the robot has been stopped.

    Attributes: ``motion`` (what was commanded), ``timeout`` (s), ``errors`` (remaining error per
    joint / base quantity when known, in m or rad).
    """

    def __init__(self, message: str, *, motion: str, timeout: float, errors: dict | None = None):
        self.motion = motion
        self.timeout = timeout
        self.errors = dict(errors or {})
        super().__init__(message)

    def __reduce__(self):
        return (_rebuild_timeout, (str(self), self.motion, self.timeout, self.errors))


def _rebuild_timeout(message, motion, timeout, errors):
    return MotionTimeout(message, motion=motion, timeout=timeout, errors=errors)


class MissingSDKError(JoinError, ImportError):
    """A robot SDK (stretch_body, kortex_api, pyrealsense2) that is not installed; says how to get it."""


class RobotStateError(JoinError, RuntimeError):
    """The robot is in a state that does not allow the request (not started, not homed, stopped,
    a reading outside the model's joint ranges)."""


class RobotNotReady(RobotStateError):
    """The SDK would ignore the command (it logs a warning and does nothing): raised instead of
    waiting for a motion that will never start, before moving or as soon as it shows mid-motion.

    ``reason`` is one of `REASONS`: ``"not started"`` (``Robot.startup()`` was not called),
    ``"not homed"``, ``"runstop"`` (the runstop button is pressed), ``"collision stop"`` (the
    SDK's self-collision manager blocks a joint in the commanded direction); ``joints`` names the
    joints concerned where known.
    """

    REASONS = ("not started", "not homed", "runstop", "collision stop")

    def __init__(self, message: str, *, reason: str, joints: tuple[str, ...] = ()):
        if reason not in self.REASONS:
            raise ValueError(f"RobotNotReady reason must be one of {self.REASONS}, got {reason!r}")
        self.reason = reason
        self.joints = tuple(joints)
        super().__init__(message)

    def __reduce__(self):
        return (_rebuild_not_ready, (str(self), self.reason, self.joints))


def _rebuild_not_ready(message, reason, joints):
    return RobotNotReady(message, reason=reason, joints=joints)


class PlanExecutionError(JoinError, ValueError):
    """A `Plan` that cannot be turned into commands (wrong joint order, inconsistent grasp pose)."""
