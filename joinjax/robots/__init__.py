"""Robot models, the `Robot` type and its kinematics backends."""

from joinjax.robots.robot import (
    BACKENDS,
    DEFAULT_ANCHOR,
    DEFAULT_COMPLEMENT,
    REGISTRY,
    ROLES,
    Robot,
    assets_dir,
    check_role,
    load_robot,
    role_robots,
)

__all__ = ["BACKENDS", "DEFAULT_ANCHOR", "DEFAULT_COMPLEMENT", "REGISTRY", "ROLES", "Robot", "assets_dir", "check_role",
           "load_robot", "role_robots"]
