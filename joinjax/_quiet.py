"""Keep third-party import chatter off stdout.

MuJoCo's ``mujoco.mjx.warp`` ``print``s "Failed to import warp: ..." and "Failed to import
mujoco_warp: ..." on stdout whenever the optional NVIDIA Warp backend is absent (joinjax never
uses it). `silence_mjx_warp` imports that module once with stdout captured and passes what it
printed to the ``joinjax`` logger at DEBUG level. joinjax imports ``mujoco.mjx`` in one place
only, `joinjax.robots.mjx_backend` (on first use of the "mjx" kinematics backend), which calls
this first; importing joinjax itself does not import ``mujoco.mjx`` at all.
"""

from __future__ import annotations

import contextlib
import io
import logging
import sys

log = logging.getLogger("joinjax")


def silence_mjx_warp() -> str:
    """Import ``mujoco.mjx.warp`` with stdout captured; returns what it printed ('' if already
    imported, or when the import itself fails: the real import will then raise where it is used)."""
    if "mujoco.mjx.warp" in sys.modules:
        return ""
    captured = io.StringIO()
    with contextlib.redirect_stdout(captured):
        try:
            import mujoco.mjx.warp  # noqa: F401
        except Exception:  # noqa: BLE001 - not ours to report here
            return ""
    text = captured.getvalue()
    for line in text.splitlines():
        log.debug("mujoco.mjx.warp at import: %s", line)
    return text


class StderrHandler(logging.StreamHandler):
    """A `logging.StreamHandler` on whatever ``sys.stderr`` is when a record comes.

    Hydra configures logging once per job and a plain handler keeps the stream it was given:
    after a wrapper (or a test's capture) swaps ``sys.stderr`` back, it would write to a stale,
    possibly closed, stream. The command line's console handlers are this one
    (``configs/hydra/*_logging/joinjax.yaml``).
    """

    def __init__(self, level=logging.NOTSET):
        super().__init__(sys.stderr)
        self.setLevel(level)

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, _value):  # the current sys.stderr is always used
        pass
