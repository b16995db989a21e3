"""Shared by the robot-model tests: comparing a regenerated MJCF with the committed one."""

from __future__ import annotations

import math
import re

import pytest

_NUMBER = re.compile(r"-?\d+(?:\.\d*)?(?:e[-+]?\d+)?")


def mjcf_differences(new: str, committed: str, rel: float = 1e-14) -> list[str]:
    """Lines where ``new`` and ``committed`` differ other than in float round-off: text outside
    numbers must match exactly, numbers to ``rel`` (a few ulp: the generator's float64 sums and
    matrix products round differently on other CPUs' numpy kernels in the last digit)."""
    a, b = new.splitlines(), committed.splitlines()
    if len(a) != len(b):
        return [f"{len(a)} lines regenerated, {len(b)} committed"]
    out = []
    for i, (x, y) in enumerate(zip(a, b)):
        if x == y:
            continue
        nx, ny = _NUMBER.findall(x), _NUMBER.findall(y)
        same_text = _NUMBER.sub("#", x) == _NUMBER.sub("#", y) and len(nx) == len(ny)
        if not same_text or not all(math.isclose(float(u), float(v), rel_tol=rel, abs_tol=1e-300) for u, v in zip(nx, ny)):
            out.append(f"line {i + 1}:\n  new:       {x}\n  committed: {y}")
    return out


@pytest.fixture(scope="session")
def mjcf_diff():
    return mjcf_differences
