"""Build step of the wheel: ship the top-level ``configs/``, ``assets/`` and ``experiments/``
scripts as package data under ``joinjax/_data/`` (everything else is in pyproject.toml).

The repository keeps those folders at its top level (the single source of truth); the copies
exist only inside the built wheel. An editable install skips the copy: `joinjax.resources`
finds the checkout's folders instead.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
#: top-level folder -> the glob patterns shipped from it
DATA = {"configs": ("**/*.yaml", "**/*.md"), "assets": ("**/*",), "experiments": ("*.py", "README.md")}


class build_py_with_data(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        for folder, patterns in DATA.items():
            src = ROOT / folder
            dst = Path(self.build_lib) / "joinjax" / "_data" / folder
            for pattern in patterns:
                for path in sorted(src.glob(pattern)):
                    if path.is_file() and "__pycache__" not in path.parts:
                        target = dst / path.relative_to(src)
                        target.parent.mkdir(parents=True, exist_ok=True)
                        shutil.copy2(path, target)


setup(cmdclass={"build_py": build_py_with_data})
