"""Shared fixtures of the robot-adapter tests."""

import pytest

from joinjax.hardware import SafetyLimits
from joinjax.robots import load_robot


@pytest.fixture(scope="module")
def stretch():
    return load_robot("stretch3")


@pytest.fixture(scope="module")
def safety(stretch):
    return SafetyLimits.from_robot(stretch)


def pytest_configure(config):
    config.addinivalue_line(
        "markers",
        "stretch_sdk: checks against the real stretch_body SDK (pip install 'joinjax[stretch]'); skipped without it",
    )
