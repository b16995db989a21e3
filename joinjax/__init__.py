"""joinjax: JOIN (Joining via Opposition, Inference, and Navigation) in JAX.

    import joinjax
    planner = joinjax.JoinPlanner()                     # Phase 1-3 behind compiled calls
    world = joinjax.scene.build_world("pour", seed=0)   # a simulated task scene
    plan = joinjax.plan_scene(world, planner)           # -> joinjax.Plan

The public surface is re-exported here; see README.md for the data flow.
"""

import logging

from joinjax import _hydra, scores
from joinjax.base_pose import BasePoseConfig, NoFeasibleBasePose
from joinjax.errors import JoinError, ShapeError, UnknownFrameError, UnknownRobotError
from joinjax.grasp import GraspConfig, NoFeasibleGrasp
from joinjax.observation import Observation
from joinjax.plan import Plan
from joinjax.planner import JoinPlanner, PlannerConfig, plan_scene
from joinjax.robots import Robot, load_robot
from joinjax.vlm.errors import AnnotationError

logging.getLogger("joinjax").addHandler(logging.NullHandler())  # library code logs; the CLI configures

# Hydra's ``planner/default`` node, generated from `PlannerConfig` (there is no YAML copy of the
# defaults): stored on import, so Hydra's compose API finds it in any program that imports joinjax
_hydra.register_configs()

__version__ = "0.1.0"

__all__ = [
    "AnnotationError", "BasePoseConfig", "GraspConfig", "JoinError", "JoinPlanner", "NoFeasibleBasePose",
    "NoFeasibleGrasp", "Observation", "Plan", "PlannerConfig", "Robot", "ShapeError", "UnknownFrameError",
    "UnknownRobotError", "load_robot", "plan_scene", "scores",
]  # fmt: skip
