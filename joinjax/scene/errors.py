"""Typed errors of the scene package."""

from __future__ import annotations

from joinjax.errors import JoinError

__all__ = ["SceneError"]


class SceneError(JoinError, ValueError):
    """A scene file that does not validate, or a scene that cannot be built.

    Attributes:
        field: dotted path of the offending field (``"objects[0].parts[1].name"``), or ``None``
            when the problem is not one field (e.g. the anchor IK failed).
        scene: the scene's name or file, when known.
    """

    def __init__(self, message: str, *, field: str | None = None, scene: str | None = None):
        self.field = field
        self.scene = scene
        prefix = f"scene {scene!r}: " if scene else ""
        super().__init__(prefix + message)

    def __reduce__(self):  # picklable despite the keyword-only constructor
        return (_rebuild, (str(self), self.field, self.scene))


def _rebuild(message: str, field: str | None, scene: str | None) -> SceneError:
    err = SceneError.__new__(SceneError)
    err.field, err.scene = field, scene
    ValueError.__init__(err, message)
    return err
