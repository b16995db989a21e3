"""Where joinjax finds its data folders: ``configs/``, ``assets/`` and the ``experiments/`` scripts.

The repository keeps them at its top level (the single source of truth); a wheel carries copies
as package data under ``joinjax/_data/`` (setup.py's build step). A folder is looked up in this
order, the first that holds its marker file wins:

    1. the environment variable (JOINJAX_CONFIGS, JOINJAX_ASSETS, JOINJAX_EXPERIMENTS), if set:
       it must then hold the marker, or `ResourceNotFound` says so (no silent fallback);
    2. the installed package data, ``joinjax/_data/<name>`` (a wheel install);
    3. the checkout the package was imported from, ``<repo>/<name>`` (an editable install, or
       PYTHONPATH pointing at a checkout).

Only the marker decides, so a stray ``site-packages/configs`` of another package is never taken
for ours.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from joinjax.errors import JoinError

__all__ = ["FOLDERS", "ResourceNotFound", "assets_dir", "configs_dir", "data_dir", "experiments_dir", "package_data_dir"]

#: folder name -> (environment override, a file that must be inside it)
FOLDERS: dict[str, tuple[str, str]] = {
    "configs": ("JOINJAX_CONFIGS", "plan.yaml"),
    "assets": ("JOINJAX_ASSETS", "robots/stretch3.xml"),
    "experiments": ("JOINJAX_EXPERIMENTS", "benchmark.py"),
}


class ResourceNotFound(JoinError, FileNotFoundError):
    """A data folder of joinjax (configs, assets, experiments) that is not where it should be."""


def package_data_dir() -> Path:
    """``joinjax/_data`` of the imported package (exists in a wheel install only)."""
    return Path(str(resources.files("joinjax"))) / "_data"


def _checkout_dir() -> Path:
    return Path(__file__).resolve().parents[1]


def data_dir(name: str) -> Path:
    """The folder ``name`` (a key of `FOLDERS`), found as the module docstring says.

    Raises:
        ResourceNotFound: the override names a folder without the marker file, or neither the
            package data nor a checkout has it; the message names the override to set.
    """
    if name not in FOLDERS:
        raise ValueError(f"data_dir: name must be one of {sorted(FOLDERS)}; got {name!r}")
    env, marker = FOLDERS[name]
    override = os.environ.get(env)
    if override:
        path = Path(override).expanduser()
        if not (path / marker).is_file():
            raise ResourceNotFound(f"{env}={override!r} does not hold joinjax's {name}/ (no {marker} in it); "
                                   f"point {env} at a copy of the repository's {name}/ folder, or unset it")  # fmt: skip
        return path
    tried = []
    for path in (package_data_dir() / name, _checkout_dir() / name):
        if (path / marker).is_file():
            return path
        tried.append(str(path))
    raise ResourceNotFound(f"joinjax's {name}/ folder was not found (looked in {', '.join(tried)}); reinstall joinjax "
                           f"from a wheel or its repository, or set {env} to a folder holding {marker}")  # fmt: skip


def configs_dir() -> Path:
    """The Hydra config folder (``configs/``; override with JOINJAX_CONFIGS)."""
    return data_dir("configs")


def assets_dir() -> Path:
    """The robot models and scene assets (``assets/``; override with JOINJAX_ASSETS)."""
    return data_dir("assets")


def experiments_dir() -> Path:
    """The benchmark and report scripts (``experiments/``; override with JOINJAX_EXPERIMENTS)."""
    return data_dir("experiments")
