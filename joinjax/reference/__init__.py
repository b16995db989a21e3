"""Plain numpy + Pinocchio implementation of Phases 2 and 3, one candidate at a time.

The test oracle of the JAX planner (tests/reference/test_reference_agreement.py: per-candidate
scores to 1e-5 in float64, the same filter verdicts and the same choices) and its benchmark
peer (experiments/benchmark.py). Same formulas, filters, seeds, iteration counts and
tolerances as `joinjax.base_pose` / `joinjax.grasp`; kinematics from Pinocchio on the same
MJCF (`joinjax.reference.kinematics`), none of joinjax's JAX code.

    from joinjax.reference import ReferenceBasePose, ReferenceGrasp
    ref = ReferenceBasePose(BasePoseConfig(...))(problem)       # a BasePoseProblem
    g = ReferenceGrasp(GraspConfig(...))(grasp_problem)          # a GraspProblem
"""

from joinjax._optional import require

require("pinocchio", needed_for="joinjax.reference (the numpy + Pinocchio oracle)")  # the `reference` extra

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
