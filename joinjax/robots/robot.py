"""`Robot` and `load_robot`: the one way the rest of joinjax touches kinematics.

    robot = joinjax.load_robot("stretch3")
    p, R = robot.fk(q, "link_grasp_center")      # p[..., 3], R[..., 3, 3] in the world frame
    J = robot.jacobian(q, "link_grasp_center")   # J[..., 6, nv]: linear rows first, world-aligned
                                                 # axes at the frame origin (LOCAL_WORLD_ALIGNED)

``q`` may have any leading batch shape; everything is a pure JAX function of ``q`` (safe under
jit, vmap and grad), float32 by default and float64 when ``jax_enable_x64`` is on. The model is
held as an MJX model (`mjx.put_model` of our MJCF); two backends evaluate it:

* ``"chain"`` (default): the lean evaluator of `joinjax.robots.chain` over the MJX model arrays,
  walking only the frame's own chain. Fastest by measurement (experiments/bench_kinematics.py).
* ``"mjx"``: `mjx.kinematics` + `mjx.jac`, MuJoCo's own JAX pipeline; the tested reference.
"""

from __future__ import annotations

import functools
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from joinjax.errors import ShapeError, UnknownFrameError, UnknownRobotError
from joinjax.robots import jaco2, kinova_gen3, stretch3, tiago
from joinjax.robots.chain import BodyTree, Chain
from joinjax.robots.mjx_backend import site_pose, site_pose_jacobian
from joinjax.robots.spec import RobotSpec

BACKENDS = ("chain", "mjx")
REGISTRY: dict[str, RobotSpec] = {
    kinova_gen3.NAME: kinova_gen3.SPEC,
    stretch3.NAME: stretch3.SPEC,
    jaco2.NAME: jaco2.SPEC,
    tiago.NAME: tiago.SPEC,
}


def assets_dir() -> Path:
    """The ``assets/`` folder: the installed package data or the checkout (override with the
    JOINJAX_ASSETS environment variable); see `joinjax.resources`."""
    from joinjax.resources import assets_dir as _assets_dir

    return _assets_dir()


class Robot:
    """A robot model with batched, differentiable forward kinematics and Jacobians.

    Attributes: ``name``, ``mj_model`` (C MuJoCo), ``mjx_model`` (MJX, built on first use in the
    current precision), ``joint_names``, ``lower`` / ``upper`` (joint limits; -inf / +inf for
    unlimited joints), ``frames`` (site names), ``nq`` / ``nv``, ``home``, ``velocity_limit``.
    """

    def __init__(self, spec: RobotSpec, mj_model: mujoco.MjModel, backend: str = "chain"):
        if backend not in BACKENDS:
            raise ValueError(f"unknown backend {backend!r}; choose one of {BACKENDS}")
        self.spec = spec
        self.name = spec.name
        self.mj_model = mj_model
        self.backend = backend
        self.nq, self.nv = int(mj_model.nq), int(mj_model.nv)
        self.joint_names = tuple(mj_model.joint(j).name for j in range(mj_model.njnt))
        limited = mj_model.jnt_limited.astype(bool)
        self.lower = np.where(limited, mj_model.jnt_range[:, 0], -np.inf)
        self.upper = np.where(limited, mj_model.jnt_range[:, 1], np.inf)
        self.frames = tuple(mj_model.site(s).name for s in range(mj_model.nsite))
        self.home = np.asarray(spec.home, dtype=np.float64)
        self.velocity_limit = np.asarray(spec.velocity_limit, dtype=np.float64)
        self.tool_frame = spec.tool_frame
        self._mjx: dict[bool, tuple] = {}
        if self.home.shape != (self.nq,) or self.velocity_limit.shape != (self.nv,):
            raise ShapeError(f"robot spec {spec.name!r}: home / velocity_limit do not match nq={self.nq}")

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, backend={self.backend!r}, frames={len(self.frames)})"

    # ---------------------------------------------------------------- model handles
    @property
    def mjx_model(self):
        return self._mjx_handles()[0]

    def _mjx_handles(self):
        from mujoco import mjx

        x64 = bool(jax.config.jax_enable_x64)
        if x64 not in self._mjx:
            # concrete arrays even when first asked for inside a jit trace
            with jax.ensure_compile_time_eval():
                m = mjx.put_model(self.mj_model, impl="jax")
                self._mjx[x64] = (m, mjx.make_data(m, impl="jax"))
        return self._mjx[x64]

    def frame_id(self, frame: str) -> int:
        """Site index of ``frame``; `UnknownFrameError` lists the valid names."""
        if frame not in self.frames:
            raise UnknownFrameError(
                f"robot {self.name!r} has no frame {frame!r}; valid frames: {', '.join(self.frames)}"
            )
        return self.frames.index(frame)

    @functools.lru_cache(maxsize=None)
    def chain(self, frame: str) -> Chain:
        """The static chain of ``frame`` (built once per frame)."""
        return Chain.from_model(self.mj_model, self.frame_id(frame))

    @functools.cached_property
    def tree(self) -> BodyTree:
        """The static body tree (all bodies), for `body_poses`."""
        return BodyTree.from_model(self.mj_model)

    def body_id(self, name: str) -> int:
        bid = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_BODY, name)
        if bid < 0:
            names = [self.mj_model.body(b).name for b in range(self.mj_model.nbody)]
            raise UnknownFrameError(f"robot {self.name!r} has no body {name!r}; bodies: {', '.join(names)}")
        return bid

    def body_poses(self, q):
        """World poses of every body: ``(p[..., nbody, 3], R[..., nbody, 3, 3])`` (one tree walk)."""
        return self._batched(self.tree.poses, q)

    def joint_index(self, name: str) -> int:
        if name not in self.joint_names:
            raise KeyError(f"robot {self.name!r} has no joint {name!r}; joints: {', '.join(self.joint_names)}")
        return self.joint_names.index(name)

    # ---------------------------------------------------------------- kinematics
    def fk(self, q, frame: str, *, backend: str | None = None):
        """World pose of ``frame``: ``(p[..., 3], R[..., 3, 3])`` for ``q[..., nq]``."""
        kernel = self._kernel(frame, backend, jacobian=False)
        return self._batched(kernel, q)

    def jacobian(self, q, frame: str, *, backend: str | None = None):
        """Geometric Jacobian ``J[..., 6, nv]`` of ``frame``: rows (v; w), world axes at the frame."""
        return self.fk_jacobian(q, frame, backend=backend)[2]

    def fk_jacobian(self, q, frame: str, *, backend: str | None = None):
        """``(p, R, J)`` in one pass (the chain evaluator shares the walk)."""
        kernel = self._kernel(frame, backend, jacobian=True)
        return self._batched(kernel, q)

    def _kernel(self, frame: str, backend: str | None, *, jacobian: bool):
        backend = backend or self.backend
        if backend not in BACKENDS:
            raise ValueError(f"unknown backend {backend!r}; choose one of {BACKENDS}")
        site_id = self.frame_id(frame)
        if backend == "chain":
            chain = self.chain(frame)
            return chain.fk_jacobian if jacobian else chain.fk
        m, d0 = self._mjx_handles()
        if jacobian:
            body_id = int(self.mj_model.site_bodyid[site_id])
            return functools.partial(site_pose_jacobian, m, d0, site_id, body_id)
        return functools.partial(site_pose, m, d0, site_id)

    def _batched(self, kernel, q):
        q = self.check_q(q)
        batch = q.shape[:-1]
        out = jax.vmap(kernel)(q.reshape((-1, self.nq)))
        return jax.tree.map(lambda a: a.reshape(batch + a.shape[1:]), out)

    def check_q(self, q) -> jax.Array:
        """``q`` as a floating JAX array of shape (..., nq), or a `ShapeError` naming the joints."""
        q = jnp.asarray(q)
        if not jnp.issubdtype(q.dtype, jnp.floating):
            q = q.astype(jnp.result_type(float))
        if q.ndim == 0 or q.shape[-1] != self.nq:
            raise ShapeError(
                f"robot {self.name!r} takes q[..., {self.nq}] ordered as ({', '.join(self.joint_names)}); "
                f"got shape {tuple(q.shape)}"
            )
        return q

    def clip(self, q):
        """``q`` clipped into the joint limits (unlimited joints untouched)."""
        return jnp.clip(q, jnp.asarray(self.lower, q.dtype), jnp.asarray(self.upper, q.dtype))

    def within_limits(self, q, tol: float = 0.0):
        """True where every joint of ``q[..., nq]`` lies within its limits (+- ``tol``)."""
        lo, hi = jnp.asarray(self.lower, q.dtype), jnp.asarray(self.upper, q.dtype)
        return jnp.all((q >= lo - tol) & (q <= hi + tol), axis=-1)


@functools.lru_cache(maxsize=16)
def _load(name: str, backend: str, options: tuple) -> Robot:
    spec = REGISTRY[name]
    mj_spec = mujoco.MjSpec.from_file(str(assets_dir() / "robots" / spec.asset))
    if spec.edit is not None:
        spec.edit(mj_spec, **dict(options))
    elif options:
        raise TypeError(f"robot {name!r} takes no load options; got {dict(options)}")
    return Robot(spec, mj_spec.compile(), backend=backend)


def load_robot(name: str, *, backend: str = "chain", **options) -> Robot:
    """Load a registered robot (``"kinova_gen3"``, ``"stretch3"``, ``"jaco2"`` or ``"tiago"``).

    ``backend`` picks the default kinematics backend ("chain" or "mjx"); ``options`` go to the
    robot's spec edit (``kinova_gen3``: ``tool_offset`` in metres). Loaded robots are cached.
    """
    if name not in REGISTRY:
        raise UnknownRobotError(f"unknown robot {name!r}; registered robots: {', '.join(sorted(REGISTRY))}")
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of {BACKENDS}")
    return _load(name, backend, tuple(sorted(options.items())))
