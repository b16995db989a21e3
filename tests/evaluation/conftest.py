"""Shared fixtures of the evaluation tests: one coarse planner and one planned scene per session.

The planner uses the `smoke` experiment's coarse density (configs/experiment/smoke.yaml), so
its first compilation is short, and JAX's persistent compilation cache, so later sessions (and
the multirun test's worker processes) load it instead of compiling.
"""

import numpy as np
import pytest

SMOKE_PLANNER = {
    "base_pose": {"spacing": 0.2, "n_headings": 6},
    "grasp": {"n_seeds": 2, "point_bucket": 2048},
}
SCENE, SEED = "box_lift", 0


@pytest.fixture(scope="session")
def planner():
    from joinjax.cli import enable_compilation_cache
    from joinjax.evaluation.kinematics import StretchKinematics
    from joinjax.planner import JoinPlanner, PlannerConfig

    enable_compilation_cache()
    p = JoinPlanner(PlannerConfig.from_dict(SMOKE_PLANNER))
    return p, StretchKinematics(p.complement)


@pytest.fixture(scope="session")
def planned(planner):
    """(world, proposal) of JOIN on the test scene."""
    from joinjax.evaluation.methods import METHODS, propose
    from joinjax.evaluation.noise import NoiseConfig, NoisyAnnotator, NoisyObserver
    from joinjax.scene import OracleAnnotator, build_world

    p, kin = planner
    world = build_world(SCENE, SEED)
    rng = np.random.default_rng(0)
    ann = NoisyAnnotator(OracleAnnotator(world), NoiseConfig(), rng)
    proposal = propose(METHODS["join"], world, p, ann, NoisyObserver(world, NoiseConfig(), rng), rng, kin)
    return world, proposal
