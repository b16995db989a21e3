"""joinjax: JOIN (Joining via Opposition, Inference, and Navigation) in JAX.

The public surface is re-exported here; see README.md for the data flow.
"""

from joinjax.errors import JoinError, ShapeError, UnknownFrameError, UnknownRobotError
from joinjax.robots import Robot, load_robot

__version__ = "0.1.0"

__all__ = ["JoinError", "Robot", "ShapeError", "UnknownFrameError", "UnknownRobotError", "load_robot"]
