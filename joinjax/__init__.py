"""joinjax: JOIN (Joining via Opposition, Inference, and Navigation) in JAX.

    import joinjax
    planner = joinjax.JoinPlanner()                     # Phase 1-3 behind compiled calls
    world = joinjax.scene.build_world("pour", seed=0)   # a simulated task scene
    plan = joinjax.plan_scene(world, planner)           # -> joinjax.Plan

The public surface is re-exported here; see README.md for the data flow.
"""

import logging

from joinjax._quiet import silence_mjx_warp

silence_mjx_warp()  # before anything imports mujoco.mjx: it prints twice on stdout without Warp
logging.getLogger("joinjax").addHandler(logging.NullHandler())  # library code logs; the CLI configures

from joinjax import scores  # noqa: E402
from joinjax.base_pose import BasePoseConfig, NoFeasibleBasePose  # noqa: E402
from joinjax.errors import JoinError, ShapeError, UnknownFrameError, UnknownRobotError  # noqa: E402
from joinjax.grasp import GraspConfig, NoFeasibleGrasp  # noqa: E402
from joinjax.observation import Observation  # noqa: E402
from joinjax.plan import Plan  # noqa: E402
from joinjax.planner import JoinPlanner, PlannerConfig, plan_scene  # noqa: E402
from joinjax.robots import Robot, load_robot  # noqa: E402
from joinjax.vlm.errors import AnnotationError  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "AnnotationError", "BasePoseConfig", "GraspConfig", "JoinError", "JoinPlanner", "NoFeasibleBasePose",
    "NoFeasibleGrasp", "Observation", "Plan", "PlannerConfig", "Robot", "ShapeError", "UnknownFrameError",
    "UnknownRobotError", "load_robot", "plan_scene", "scores",
]  # fmt: skip
