"""`RobotSpec`: what joinjax needs to know about a robot besides its MJCF model."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class RobotSpec:
    """A registered robot: its MJCF file under ``assets/robots`` and its named configurations.

    ``edit(spec, **options)`` may change the `mujoco.MjSpec` before it is compiled (e.g. the Gen3
    tool offset); ``load_robot(name, **options)`` passes its keyword options through.
    """

    name: str
    asset: str
    home: np.ndarray
    tool_frame: str
    velocity_limit: np.ndarray
    edit: Callable | None = None
    named_configurations: dict[str, np.ndarray] = field(default_factory=dict)
