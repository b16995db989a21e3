"""Robot models, the `Robot` type and its kinematics backends."""

from joinjax.robots.robot import BACKENDS, REGISTRY, Robot, assets_dir, load_robot

__all__ = ["BACKENDS", "REGISTRY", "Robot", "assets_dir", "load_robot"]
