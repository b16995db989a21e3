"""Typed errors of joinjax. Each message says what was wrong and what would be valid."""

from __future__ import annotations


class JoinError(Exception):
    """Base class of every error joinjax raises on purpose."""


class UnknownRobotError(JoinError, KeyError):
    """A robot name that is not registered."""

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0]) if self.args else ""


class UnknownFrameError(JoinError, KeyError):
    """A frame (site) name that the robot model does not have."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class ShapeError(JoinError, ValueError):
    """An array whose shape does not match what the function needs."""


class RobotSpecError(JoinError, ValueError):
    """A robot that cannot be loaded as asked: a `RobotSpec` that contradicts itself or its MJCF
    model (joint limits with lower > upper), or a load option or backend out of range; the
    message names the robot and the field."""


class UnknownRobotOptionError(RobotSpecError, TypeError):
    """A load option the robot does not take (a TypeError too, as for an unknown keyword)."""


class UnsupportedModelError(JoinError, ValueError):
    """An MJCF model using a feature the kinematics backends do not implement."""


class MissingDependency(JoinError, ImportError):
    """An optional dependency that is not installed; the message names the extra that brings it
    (``pip install 'joinjax[<extra>]'``). See `joinjax._optional.require`."""
