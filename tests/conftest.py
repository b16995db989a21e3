"""Test-suite set-up: float64 JAX (the kinematics tolerances are float64 ones), CPU only."""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
