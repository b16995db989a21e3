"""The MJX backend: `mjx.kinematics` (+ `mjx.com_pos`, `mjx.jac`) of the whole model.

This is MuJoCo's own JAX pipeline, the reference the lean chain evaluator is tested against.
It computes every body of the model on every call, so it is much slower per configuration
than the chain evaluator (see experiments/bench_kinematics.py); it stays a verified backend.
Kernels take ONE configuration ``q[nq]``; `Robot` vmaps them.

Imported lazily (by `joinjax.robots.robot.Robot` on first use of the "mjx" backend): importing
this module imports ``mujoco.mjx``, with `joinjax._quiet.silence_mjx_warp` first.
"""

from __future__ import annotations

import jax.numpy as jnp

from joinjax._quiet import silence_mjx_warp

silence_mjx_warp()  # before the first import of mujoco.mjx: it prints twice on stdout without Warp
from mujoco import mjx  # noqa: E402


def site_pose(mjx_model, data0, site_id: int, q):
    """(p_world_site[3], R_world_site[3, 3]) from `mjx.kinematics` at ``q``."""
    d = mjx.kinematics(mjx_model, data0.replace(qpos=q))
    return d.site_xpos[site_id], d.site_xmat[site_id].reshape(3, 3)


def body_pose(mjx_model, data0, body_id: int, q):
    """(p_world_body[3], R_world_body[3, 3]) of a body's frame from `mjx.kinematics` at ``q``."""
    d = mjx.kinematics(mjx_model, data0.replace(qpos=q))
    return d.xpos[body_id], d.xmat[body_id].reshape(3, 3)


def _jacobian_at(mjx_model, data0, q, point):
    """``point(d) -> (p, R, body_id)`` after kinematics, and J[6, nv] from `mjx.jac` at ``p``."""
    d = mjx.com_pos(mjx_model, mjx.kinematics(mjx_model, data0.replace(qpos=q)))
    p, R, body_id = point(d)
    jacp, jacr = mjx.jac(mjx_model, d, p, body_id)
    return p, R, jnp.concatenate([jacp.T, jacr.T], axis=0)


def site_pose_jacobian(mjx_model, data0, site_id: int, body_id: int, q):
    """(p, R, J[6, nv]) with J from `mjx.jac` at the site origin: linear rows first, world axes."""
    return _jacobian_at(mjx_model, data0, q, lambda d: (d.site_xpos[site_id], d.site_xmat[site_id].reshape(3, 3), body_id))


def body_pose_jacobian(mjx_model, data0, body_id: int, q):
    """(p, R, J[6, nv]) at a body's origin (as `site_pose_jacobian`)."""
    return _jacobian_at(mjx_model, data0, q, lambda d: (d.xpos[body_id], d.xmat[body_id].reshape(3, 3), body_id))
