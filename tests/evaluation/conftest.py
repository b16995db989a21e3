"""Shared fixtures of the evaluation tests: the session's planner and one planned scene per session.

The planner is tests/conftest.py's `join_planner`, at the `smoke` experiment's coarse density
(configs/experiment/smoke.yaml), so its compilation is short and the multirun test's worker
processes (same config, float32) load it from the session's compilation cache.
"""

import numpy as np
import pytest

SCENE, SEED = "box_lift", 0


@pytest.fixture(scope="session")
def planner(join_planner):
    """(JoinPlanner, RobotKinematics) of the session."""
    from joinjax.evaluation.kinematics import RobotKinematics

    return join_planner, RobotKinematics(join_planner.complement)


@pytest.fixture(scope="session")
def planned(planner, get_world):
    """(world, proposal) of JOIN on the test scene."""
    from joinjax.evaluation.methods import METHODS, propose
    from joinjax.evaluation.noise import NoiseConfig, NoisyAnnotator, NoisyObserver
    from joinjax.scene import OracleAnnotator

    p, kin = planner
    world = get_world(SCENE, SEED)
    rng = np.random.default_rng(0)
    ann = NoisyAnnotator(OracleAnnotator(world), NoiseConfig(), rng)
    proposal = propose(METHODS["join"], world, p, ann, NoisyObserver(world, NoiseConfig(), rng), rng, kin)
    return world, proposal
