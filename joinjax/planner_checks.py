"""What `joinjax.planner.JoinPlanner` checks at its entry points, before any phase runs: the
observations (wide and close view), the annotator, the obstacle world, the close-view callback,
and the Phase-3 settings that need the robot. Each bad input is a typed error naming its field."""

from __future__ import annotations

import numpy as np

from joinjax.collision import CollisionWorld
from joinjax.config_checks import ConfigError
from joinjax.errors import JoinError, ShapeError
from joinjax.grasp import GraspConfig, GraspPlanner
from joinjax.robots import Robot
from joinjax.untrusted import InputError


def check_observation(obs, anchor: Robot, complement: Robot, field: str = "obs") -> None:
    """`InputError` naming ``field`` (``obs``, ``close_view``) unless ``obs`` is an `Observation`;
    `ShapeError` unless it holds one configuration of each robot."""
    from joinjax.observation import Observation

    if not isinstance(obs, Observation):
        what = "close_view(q) must return" if field == "close_view" else f"{field} must be"
        raise InputError(f"{what} a joinjax.Observation (joint states, RGB-D, intrinsics, camera pose, task), got "
                         f"{type(obs).__name__}", field=field)  # fmt: skip
    for role, robot, q in (("anchor", anchor, obs.q_anchor), ("complement", complement, obs.q_complement)):
        check_q(role, robot, q)


def check_obstacles(obstacles) -> None:
    """`InputError` unless ``obstacles`` is a `CollisionWorld`."""
    if not isinstance(obstacles, CollisionWorld):
        raise InputError(f"obstacles must be a joinjax.collision.CollisionWorld (e.g. world.collision_world(), or "
                         f"CollisionWorld.empty() for none), got {type(obstacles).__name__}", field="obstacles")  # fmt: skip


def check_close_view(close_view) -> None:
    """`InputError` unless ``close_view`` is callable (q -> Observation)."""
    if not callable(close_view):
        raise InputError(f"close_view must be a function q -> Observation (the close-range view at q), got "
                         f"{type(close_view).__name__}", field="close_view")  # fmt: skip


def check_q(role: str, robot: Robot, q) -> None:
    """`ShapeError` unless ``q`` (an Observation's ``q_<role>``) holds one configuration of ``robot``."""
    if np.shape(q) != (robot.nq,):
        raise ShapeError(f"Observation.q_{role} has shape {np.shape(q)}; the planner's {role} {robot.name} takes "
                         f"{robot.nq} values ({', '.join(robot.joint_names)})")  # fmt: skip


def check_annotator(annotator) -> None:
    """`InputError` unless ``annotator`` has ``annotate(rgb, task, refine_description=...)``."""
    if not callable(getattr(annotator, "annotate", None)):
        raise InputError(f"annotator must have an annotate(rgb, task, refine_description=None) method returning a "
                         f"joinjax.vlm.Annotation (e.g. a GeminiAnnotator or an OracleAnnotator), got "
                         f"{type(annotator).__name__}", field="annotator")  # fmt: skip


def grasp_planner(complement: Robot, cfg: GraspConfig) -> GraspPlanner:
    """Phase 3 for ``complement``; a setting the robot cannot take (``virtual_joints`` that are not
    its base joints) is a `ConfigError` naming the field and what the robot has."""
    spec = complement.spec
    bad = [j for j in cfg.virtual_joints or () if j not in spec.base_joints]
    if bad:
        raise ConfigError(f"{bad} are not base joints of the {spec.name}; valid: {list(spec.base_joints)} (null: the "
                          f"robot's default {list(spec.virtual_joints)})", field="planner.grasp.virtual_joints")  # fmt: skip
    try:
        return GraspPlanner(complement, cfg)
    except JoinError:
        raise
    except ValueError as err:  # GraspConfig.for_robot: what else needs the robot
        raise ConfigError(str(err), field="planner.grasp") from None
