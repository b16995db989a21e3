"""Shared, lazily built captures of the session's worlds (`get_world` is tests/conftest.py's)."""

from __future__ import annotations

import jax
import pytest

#: the scenes the issues ask for (the paper's four tasks, two more ADLs, and issue 11's two
#: everyday bimanual scenes)
SCENES = ("box_lift", "stir_pot", "pour", "open_bottle", "tray_lift", "open_jar", "hold_drawer", "laundry_basket")
SEEDS = (0, 1, 2)


@pytest.fixture(scope="session")
def get_capture(get_world):
    """The summon-pose (Observation, RGBD) of a (scene, seed), rendered once."""
    cache = {}

    def get(name: str, seed=0):
        key = (name, seed, bool(jax.config.jax_enable_x64))
        if key not in cache:
            cache[key] = get_world(name, seed).capture()
        return cache[key]

    return get


@pytest.fixture(scope="session")
def get_obs(get_capture):
    """The summon-pose observation of a (scene, seed)."""
    return lambda name, seed=0: get_capture(name, seed)[0]


def edit_path(data: dict, path: tuple, value) -> dict:
    """``data`` (changed in place, and returned) with the value at the key / index ``path`` set."""
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return data
