"""`Observation`'s checks on joint states, poses and depth (review s18: A6, A12)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from joinjax.camera import Intrinsics
from joinjax.observation import Observation
from joinjax.untrusted import InputError

K = Intrinsics(100.0, 100.0, 31.5, 17.5, 64, 36)
FIELDS = dict(q_anchor=np.zeros(7), T_world_anchor_base=np.eye(4), q_complement=np.zeros(10),
              rgb=np.zeros((36, 64, 3), np.uint8), depth=np.full((36, 64), 1.5, np.float32), intrinsics=K,
              T_world_cam=np.eye(4), task="lift the box")  # fmt: skip


def observation(**changes) -> Observation:
    return Observation(**{**FIELDS, **changes})


NOT_NUMBERS = {
    "numeric text": lambda a: np.asarray(a).astype(str),
    "bytes": lambda a: np.asarray(a).astype(bytes),
    "bools": lambda a: np.asarray(a).astype(bool),
    "text list": lambda a: np.asarray(a).astype(str).tolist(),
    "objects": lambda a: np.asarray(a).astype(object),
}  # fmt: skip


@pytest.mark.parametrize("kind", NOT_NUMBERS)
@pytest.mark.parametrize("field", ["q_anchor", "q_complement", "T_world_anchor_base", "T_world_cam"])
def test_joint_states_and_poses_that_are_text_bytes_or_bools_are_input_errors_naming_the_field(field, kind):
    # float64 parsed "0.1" and b"1" as numbers and read True as 1 rad: docs/inputs.md promises a refusal
    value = NOT_NUMBERS[kind](FIELDS[field])
    with pytest.raises(InputError, match=f"Observation.{field} must be an array of numbers") as info:
        observation(**{field: value})
    assert info.value.field == field
    # integers are numbers: kept exactly, as float64
    ints = np.asarray(FIELDS[field]).astype(np.int32)
    kept = getattr(observation(**{field: ints}), field)
    assert kept.dtype == np.float64 and np.array_equal(kept, FIELDS[field])


def test_depth_beyond_float32_is_no_depth_without_a_warning():
    depth = np.full((36, 64), 1.5)
    depth[:, :8] = 1e39  # float64 values float32 cannot hold: numpy warned "overflow encountered in cast"
    depth[:, 8:16] = -1e39
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        obs = observation(depth=depth)
    assert obs.depth.dtype == np.float32
    assert np.isposinf(obs.depth[:, :8]).all() and np.isneginf(obs.depth[:, 8:16]).all()
    np.testing.assert_array_equal(obs.depth[:, 16:], 1.5)
