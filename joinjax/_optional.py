"""Optional dependencies: imported where they are used, with an error that names the extra.

    pinocchio = require("pinocchio", extra="reference", needed_for="joinjax.reference")

The extras of pyproject.toml: ``reference`` (pin), ``report`` (matplotlib), ``slurm``
(hydra-submitit-launcher), ``viz`` (hello-robot-stretch-urdf); ``make test`` installs them all.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from joinjax.errors import MissingDependency

__all__ = ["DISTRIBUTIONS", "require"]

#: importable module -> (PyPI distribution, joinjax extra)
DISTRIBUTIONS: dict[str, tuple[str, str]] = {
    "pinocchio": ("pin", "reference"),
    "matplotlib": ("matplotlib", "report"),
    "hydra_plugins.hydra_submitit_launcher": ("hydra-submitit-launcher", "slurm"),
    "stretch_urdf": ("hello-robot-stretch-urdf", "viz"),
}


def require(module: str, *, needed_for: str, extra: str | None = None) -> ModuleType:
    """``import module``, or raise `MissingDependency` saying which extra installs it.

    Raises:
        MissingDependency: ``module`` (or one of its own imports) is not installed.
    """
    try:
        return importlib.import_module(module)
    except ImportError as err:
        dist, default_extra = DISTRIBUTIONS.get(module, (module, None))
        extra = extra or default_extra
        how = f"pip install 'joinjax[{extra}]'" if extra else f"pip install {dist}"
        raise MissingDependency(f"{needed_for} needs {dist} (module {module}), which is not installed "
                                f"({err}); {how}") from err  # fmt: skip
