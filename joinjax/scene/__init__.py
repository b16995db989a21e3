"""Simulated task scenes: the scene schema, world building, the ray-cast head camera, the oracle.

    from joinjax.scene import build_world, OracleAnnotator
    world = build_world("pour", seed=0)          # configs/scene/pour.yaml
    obs = world.observe()                        # joinjax.observation.Observation
    ann = OracleAnnotator(world).annotate(obs.rgb, obs.task)

* `load_scene`, `SceneConfig` and its parts (`joinjax.scene.schema`): the YAML schema;
* `build_world`, `World`, `TaskTruth`, `ObjectState` (`joinjax.scene.world`, `joinjax.scene.build`);
* `render`, `RGBD`, `aim_head`, `DEFAULT_INTRINSICS` (`joinjax.scene.depth`);
* `OracleAnnotator` (`joinjax.scene.oracle`);
* `resolve_task_motion` (`joinjax.scene.task`): the scene's ``task_motion`` as a world-frame
  `joinjax.task_motion.TaskMotion`;
* `SceneError`: every scene problem, naming the field.
"""

from joinjax.scene.build import build_world
from joinjax.scene.depth import DEFAULT_INTRINSICS, RGBD, aim_head, render
from joinjax.scene.errors import SceneError
from joinjax.scene.loading import load_scene, scene_names, scenes_dir
from joinjax.scene.oracle import OracleAnnotator
from joinjax.scene.schema import SceneConfig
from joinjax.scene.task import resolve_task_motion
from joinjax.scene.world import ObjectState, TaskTruth, World

__all__ = [
    "DEFAULT_INTRINSICS",
    "RGBD",
    "ObjectState",
    "OracleAnnotator",
    "SceneConfig",
    "SceneError",
    "TaskTruth",
    "World",
    "aim_head",
    "build_world",
    "load_scene",
    "render",
    "resolve_task_motion",
    "scene_names",
    "scenes_dir",
]
