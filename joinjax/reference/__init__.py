"""Plain numpy + Pinocchio + coal implementation of Phases 2 and 3, one candidate at a time.

The test oracle of the JAX planner (tests/reference/test_reference_agreement.py) and its
benchmark peer (experiments/benchmark.py). Same formulas, filters, seeds, iteration counts and
tolerances as `joinjax.base_pose` / `joinjax.grasp`, written again in numpy.

Its own (none of it is the planner's code or the planner's derived data):
  * kinematics: Pinocchio on the MJCF (`joinjax.reference.kinematics`), float64;
  * collision geometry: the MJCF's collision boxes as they are (the planner checks spheres
    fitted to them), posed by MuJoCo's ``mj_kinematics`` and measured exactly by coal, the
    footprint / arm geom sets read off the MJCF's tree (`joinjax.reference.collision`; Phase
    3's arm set: the lift's subtree but the gripper's palm and fingers, named as in the MJCF);
  * the gripper: the MJCF's palm and finger boxes opened about the official URDF's finger
    joints by a closed-form angle (`joinjax.reference.gripper`), not `joinjax.grasp.GripperModel`;
  * the reach / look-at seed constants, fitted on Pinocchio FK; the scores (`scores`); the
    line-of-sight test; so3_log (scipy).

Shared with the planner, and why:
  * the robot's description: assets/robots/stretch3.xml (the model under test; its joint, body,
    site and geom names) and, for the finger joints only, the URDF it was generated from;
    `joinjax.robots.stretch3`'s joint order (checked against both Pinocchio's and MuJoCo's
    reading of the MJCF) and its joint-limit narrowing to stretch_body's ranges (a robot fact
    both sides must use); the frame / joint names of `joinjax.base_pose` and
    `joinjax.grasp` (CAMERA_FRAME, GRASP_FRAME, WRIST_FRAME, REACH_JOINTS, HEAD_JOINTS,
    ARM_JOINTS, BASE_JOINTS);
  * the settings: `BasePoseConfig` / `GraspConfig` (what is being checked is the computation
    under a setting, not the setting) and the grasp ranking's tie tolerance TIE_TOL;
  * the inputs: the problem's scene (the `CollisionWorld` primitives and their group labels
    `joinjax.collision.GROUP`, the point cloud, the free-space map of the drive filter, built by
    `joinjax.free_space` and checked by tests/test_free_space.py), read as float64;
  * the filter codes of ``removed_by`` (plain strings, written out here; the results are
    compared code by code and a test checks the names match).

Because the planner's spheres cover the exact boxes, its clearances are conservative by up to a
few centimetres: the agreement test's criterion for collision verdicts (identical except knife
edges and counted "cover flips") is stated in its docstring.

    from joinjax.reference import ReferenceBasePose, ReferenceGrasp
    ref = ReferenceBasePose(BasePoseConfig(...))(problem)       # a BasePoseProblem
    g = ReferenceGrasp(GraspConfig(...))(grasp_problem)          # a GraspProblem
"""

from joinjax._optional import require

require("pinocchio", needed_for="joinjax.reference (the numpy + Pinocchio oracle)")  # the `reference` extra (with coal)

from joinjax.reference.base_pose import ReferenceBasePose, ReferenceBasePoseResult, ReferenceStretch, candidate_grid  # noqa: E402
from joinjax.reference.grasp import ReferenceGrasp, ReferenceGraspModel, ReferenceGraspResult  # noqa: E402
from joinjax.reference.kinematics import PinocchioStretch, load_stretch  # noqa: E402

__all__ = [
    "PinocchioStretch",
    "ReferenceBasePose",
    "ReferenceBasePoseResult",
    "ReferenceGrasp",
    "ReferenceGraspModel",
    "ReferenceGraspResult",
    "ReferenceStretch",
    "candidate_grid",
    "load_stretch",
]
