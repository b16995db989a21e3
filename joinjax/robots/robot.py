"""`Robot` and `load_robot`: the one way the rest of joinjax touches kinematics.

    robot = joinjax.load_robot("stretch3")
    p, R = robot.fk(q, "link_grasp_center")      # p[..., 3], R[..., 3, 3] in the world frame
    J = robot.jacobian(q, "link_grasp_center")   # J[..., 6, nv]: linear rows first, world-aligned
                                                 # axes at the frame origin (LOCAL_WORLD_ALIGNED)

``q`` may have any leading batch shape; everything is a pure JAX function of ``q`` (safe under
jit, vmap and grad), float32 by default and float64 when ``jax_enable_x64`` is on.

A `Robot` is a pytree (`jax_dataclasses.pytree_dataclass`, as PyRoki's): its topology (names,
parent indices, joint types and addresses, the robot's role data: base / arm / head joints, tool
and camera frames) is static (`jdc.Static`), its parameters (body and site placements, joint
axes and anchors, limits, home) are array leaves, so it is passed INTO jitted functions
(``jax.jit(f)(robot, q)``) rather than closed over; two robots of the same topology share a
compilation. A new robot is data: an MJCF model plus a `RobotSpec` naming its joints and frames.
Two backends evaluate it:

* ``"chain"`` (default): the lean evaluator of `joinjax.robots.chain` over the robot's arrays,
  walking only the frame's own chain. Fastest by measurement (experiments/bench_kinematics.py).
* ``"mjx"``: `mjx.kinematics` + `mjx.jac`, MuJoCo's own JAX pipeline; the tested reference. It
  reads the C model (``mj_model``, a static host handle), not the leaves. ``mujoco.mjx`` (about
  1 s of CPU import, more under load) is imported on first use of this backend only, so a
  process that never asks for it (the planner, every evaluation worker) never imports it.
"""

from __future__ import annotations

import dataclasses
import functools
import weakref
from pathlib import Path

import jax
import jax.numpy as jnp
import jax_dataclasses as jdc
import mujoco
import numpy as np
from jaxtyping import Array, Bool, Float

from joinjax.errors import JoinError, RobotSpecError, ShapeError, UnknownFrameError, UnknownRobotError, UnknownRobotOptionError
from joinjax.robots import chain as _chain
from joinjax.robots import jaco2, kinova_gen3, stretch3, tiago
from joinjax.robots.chain import BodyChain, BodyTree, Chain
from joinjax.robots.spec import RobotSpec

BACKENDS = ("chain", "mjx")
REGISTRY: dict[str, RobotSpec] = {
    kinova_gen3.NAME: kinova_gen3.SPEC,
    stretch3.NAME: stretch3.SPEC,
    jaco2.NAME: jaco2.SPEC,
    tiago.NAME: tiago.SPEC,
}


#: the paper's pair: the wheelchair's anchor arm and the mobile complement
DEFAULT_ANCHOR = kinova_gen3.NAME
DEFAULT_COMPLEMENT = stretch3.NAME
#: the roles a registered robot can take: an anchor is a fixed-base arm (no base joints); a
#: complement is mobile (three planar base joints), sees with a head camera and grasps with a gripper
ROLES = ("anchor", "complement")


def role_robots(role: str) -> tuple[str, ...]:
    """The registered robots that can take ``role`` ("anchor" or "complement"), sorted."""
    if role not in ROLES:
        raise ValueError(f"role must be one of {ROLES}, got {role!r}")
    if role == "anchor":
        fits = [n for n, s in REGISTRY.items() if not s.base_joints and s.arm_joints]
    else:
        fits = [n for n, s in REGISTRY.items() if len(s.base_joints) == 3 and s.camera_frame and s.gripper and s.reach_joints]
    return tuple(sorted(fits))


def check_role(name: str, role: str) -> str:
    """``name`` if it names a registered robot that can take ``role``; else `UnknownRobotError`
    naming the valid robots (``robots.<role>=...`` in the configs)."""
    valid = role_robots(role)
    if name not in valid:
        what = "unknown robot" if name not in REGISTRY else f"robot {name!r} cannot be the {role}:"
        raise UnknownRobotError(
            f"robots.{role}: {what} {name!r}; valid {role} robots: {', '.join(valid)}"
            if name not in REGISTRY else f"robots.{role}: {what} valid {role} robots: {', '.join(valid)}"
        )
    return name


def assets_dir() -> Path:
    """The ``assets/`` folder: the installed package data or the checkout (override with the
    JOINJAX_ASSETS environment variable); see `joinjax.resources`."""
    from joinjax.resources import assets_dir as _assets_dir

    return _assets_dir()


#: per C model, its MJX model and data in each precision (weak: a dropped robot frees them)
_MJX: "weakref.WeakKeyDictionary[mujoco.MjModel, dict]" = weakref.WeakKeyDictionary()


@jdc.pytree_dataclass
class Robot:
    """A robot model with batched, differentiable forward kinematics and Jacobians (a pytree).

    Static: ``name``, ``joint_names``, ``frames`` (site names), ``body_names``, ``nq`` / ``nv``,
    the topology the kernels unroll (``body_parent``, ``body_joints``, ``joint_type``,
    ``joint_qposadr``, ``joint_dofadr``, ``site_body``), the roles (``tool_frame``,
    ``camera_frame``, ``base_joints``, ``arm_joints``, ``head_joints``), the default ``backend``
    and ``mj_model`` (the C MuJoCo model, a host handle compared by identity).
    Leaves (float64 numpy on the host; traced when passed into jit): ``lower`` / ``upper``
    (joint limits; -inf / +inf for unlimited joints), ``home``, ``velocity_limit`` and the
    kinematic parameters (``body_pos``, ``body_rot``, ``joint_axis``, ``joint_pos``,
    ``joint_qpos0``, ``joint_K`` / ``joint_K2`` (skew of the axis and its square),
    ``site_pos``, ``site_rot``).
    """

    lower: Float[Array, " nq"]
    upper: Float[Array, " nq"]
    home: Float[Array, " nq"]
    velocity_limit: Float[Array, " nv"]
    body_pos: Float[Array, "nbody 3"]
    body_rot: Float[Array, "nbody 3 3"]
    joint_axis: Float[Array, "njnt 3"]
    joint_pos: Float[Array, "njnt 3"]
    joint_qpos0: Float[Array, " njnt"]
    joint_K: Float[Array, "njnt 3 3"]
    joint_K2: Float[Array, "njnt 3 3"]
    site_pos: Float[Array, "nsite 3"]
    site_rot: Float[Array, "nsite 3 3"]

    name: jdc.Static[str]
    nq: jdc.Static[int]
    nv: jdc.Static[int]
    joint_names: jdc.Static[tuple[str, ...]]
    frames: jdc.Static[tuple[str, ...]]
    body_names: jdc.Static[tuple[str, ...]]
    body_parent: jdc.Static[tuple[int, ...]]
    body_joints: jdc.Static[tuple[tuple[int, ...], ...]]
    joint_type: jdc.Static[tuple[int, ...]]
    joint_qposadr: jdc.Static[tuple[int, ...]]
    joint_dofadr: jdc.Static[tuple[int, ...]]
    site_body: jdc.Static[tuple[int, ...]]
    tool_frame: jdc.Static[str]
    camera_frame: jdc.Static[str | None]
    base_joints: jdc.Static[tuple[str, ...]]
    arm_joints: jdc.Static[tuple[str, ...]]
    head_joints: jdc.Static[tuple[str, ...]]
    backend: jdc.Static[str]
    mj_model: jdc.Static[mujoco.MjModel]

    @staticmethod
    def from_model(spec: RobotSpec, mj_model: mujoco.MjModel, backend: str = "chain") -> "Robot":
        """The robot of a compiled MJCF model and its `RobotSpec` (checks the spec against it)."""
        if backend not in BACKENDS:
            raise ValueError(f"unknown backend {backend!r}; choose one of {BACKENDS}")
        nq, nv = int(mj_model.nq), int(mj_model.nv)
        joint_names = tuple(mj_model.joint(j).name for j in range(mj_model.njnt))
        frames = tuple(mj_model.site(s).name for s in range(mj_model.nsite))
        limited = mj_model.jnt_limited.astype(bool)
        home = np.asarray(spec.home, dtype=np.float64)
        velocity_limit = np.asarray(spec.velocity_limit, dtype=np.float64)
        if home.shape != (nq,) or velocity_limit.shape != (nv,):
            raise ShapeError(f"robot spec {spec.name!r}: home / velocity_limit do not match nq={nq}")
        for field, names in (("base_joints", spec.base_joints), ("arm_joints", spec.arm_joints), ("head_joints", spec.head_joints)):
            unknown = [n for n in names if n not in joint_names]
            if unknown:
                raise KeyError(f"robot spec {spec.name!r}: {field} {unknown} are not joints of the model; joints: {', '.join(joint_names)}")
        role_joints = (("reach_joints", spec.reach_joints), ("virtual_joints", spec.virtual_joints),
                       ("stow", tuple(spec.stow)), ("grasp_roll_joint", (spec.grasp_roll_joint,) if spec.grasp_roll_joint else ()))  # fmt: skip
        for field, names in role_joints:
            unknown = [n for n in names if n not in joint_names]
            if unknown:
                raise KeyError(f"robot spec {spec.name!r}: {field} {unknown} are not joints of the model; joints: {', '.join(joint_names)}")
        inverted = [j for j in range(mj_model.njnt) if mj_model.jnt_range[j, 0] > mj_model.jnt_range[j, 1]]
        if inverted:  # MuJoCo's autolimits compiles such a range as an unlimited joint
            lo, hi = mj_model.jnt_range[inverted[0]]
            raise RobotSpecError(f"robot spec {spec.name!r}: joint {joint_names[inverted[0]]!r} has range lower {lo:g} > upper "
                                 f"{hi:g}; give range=[lower, upper] with lower <= upper (MJCF or RobotSpec.edit)")  # fmt: skip
        bad = [(j, lo, hi) for j, (lo, hi) in zip(spec.virtual_joints, spec.virtual_limits) if not lo <= hi]
        if bad:
            j, lo, hi = bad[0]
            raise RobotSpecError(f"robot spec {spec.name!r}: virtual_limits of {j!r} have lower {lo:g} > upper {hi:g}; "
                                 "give one (lower, upper) pair per virtual joint with lower <= upper")  # fmt: skip
        if len(spec.virtual_limits) != len(spec.virtual_joints) or any(j not in spec.base_joints for j in spec.virtual_joints):
            raise ValueError(f"robot spec {spec.name!r}: virtual_joints {spec.virtual_joints} must be base joints "
                             f"{spec.base_joints}, one virtual_limits pair each (got {spec.virtual_limits})")  # fmt: skip
        geom_names = {mj_model.geom(g).name for g in range(mj_model.ngeom)}
        for role, names in spec.collision_geoms.items():
            unknown = [n for n in names if n not in geom_names]
            if unknown:
                raise KeyError(f"robot spec {spec.name!r}: collision_geoms[{role!r}] {unknown} are not geoms of the model")
        for field, frame in (("tool_frame", spec.tool_frame), ("camera_frame", spec.camera_frame), ("wrist_frame", spec.wrist_frame)):
            if frame is not None and frame not in frames:
                raise UnknownFrameError(f"robot spec {spec.name!r}: {field} {frame!r} is not a site of the model; sites: {', '.join(frames)}")
        topology, arrays = _chain.model_arrays(mj_model)
        return Robot(
            lower=np.where(limited, mj_model.jnt_range[:, 0], -np.inf).astype(np.float64),
            upper=np.where(limited, mj_model.jnt_range[:, 1], np.inf).astype(np.float64),
            home=home,
            velocity_limit=velocity_limit,
            **arrays,
            name=spec.name,
            nq=nq,
            nv=nv,
            joint_names=joint_names,
            frames=frames,
            body_names=tuple(mj_model.body(b).name for b in range(mj_model.nbody)),
            **topology,
            tool_frame=spec.tool_frame,
            camera_frame=spec.camera_frame,
            base_joints=tuple(spec.base_joints),
            arm_joints=tuple(spec.arm_joints),
            head_joints=tuple(spec.head_joints),
            backend=backend,
            mj_model=mj_model,
        )

    # identity, as before the pytree: a robot is a dict key / cache key by object, and its
    # leaves (numpy arrays) have no boolean equality; jit compares the static topology instead
    def __eq__(self, other) -> bool:
        return self is other

    def __hash__(self) -> int:
        return id(self)

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, backend={self.backend!r}, frames={len(self.frames)})"

    # ---------------------------------------------------------------- model handles
    @property
    def spec(self) -> RobotSpec:
        """The registered `RobotSpec` of this robot."""
        return REGISTRY[self.name]

    @property
    def mjx_model(self):
        return self._mjx_handles()[0]

    def _mjx_handles(self):
        from joinjax.robots.mjx_backend import mjx  # lazy: see the module docstring

        x64 = bool(jax.config.jax_enable_x64)
        per_model = _MJX.setdefault(self.mj_model, {})
        if x64 not in per_model:
            # concrete arrays even when first asked for inside a jit trace
            with jax.ensure_compile_time_eval():
                m = mjx.put_model(self.mj_model, impl="jax")
                per_model[x64] = (m, mjx.make_data(m, impl="jax"))
        return per_model[x64]

    def frame_id(self, frame: str) -> int:
        """Site index of ``frame``; `UnknownFrameError` lists the valid names (sites, and the bodies
        that `fk` also takes)."""
        if frame not in self.frames:
            raise UnknownFrameError(f"robot {self.name!r} has no frame {frame!r}; valid frames: {', '.join(self.frames)} "
                                    f"(sites), or a body for fk / jacobian: {', '.join(self.body_names)}")  # fmt: skip
        return self.frames.index(frame)

    def chain(self, frame: str) -> Chain | BodyChain:
        """The chain of ``frame``: one-configuration kernels ``fk(q)`` / ``fk_jacobian(q)``. A
        frame is a site (`frames`) or, where no site has the name, a body (`body_names`: the
        URDF links the model keeps as bodies)."""
        if frame not in self.frames and frame in self.body_names:
            return BodyChain(self, self.body_names.index(frame))
        return Chain(self, self.frame_id(frame))

    @property
    def tree(self) -> BodyTree:
        """All bodies: the one-configuration kernel ``poses(q)`` (see `body_poses`)."""
        return BodyTree(self)

    def body_id(self, name: str) -> int:
        if name not in self.body_names:
            raise UnknownFrameError(f"robot {self.name!r} has no body {name!r}; bodies: {', '.join(self.body_names)}")
        return self.body_names.index(name)

    def body_poses(self, q: Float[Array, "*batch nq"]) -> tuple[Float[Array, "*batch nbody 3"], Float[Array, "*batch nbody 3 3"]]:
        """World poses of every body: ``(p[..., nbody, 3], R[..., nbody, 3, 3])`` (one tree walk)."""
        return self._batched(functools.partial(_chain.body_poses, self), q)

    def joint_index(self, name: str) -> int:
        if name not in self.joint_names:
            raise KeyError(f"robot {self.name!r} has no joint {name!r}; joints: {', '.join(self.joint_names)}")
        return self.joint_names.index(name)

    def joint_indices(self, names) -> tuple[int, ...]:
        """Indices into q of the joints ``names`` (`KeyError` naming the valid joints)."""
        return tuple(self.joint_index(n) for n in names)

    @property
    def base_idx(self) -> tuple[int, ...]:
        """Indices into q of the mobile base's joints (empty for a fixed base)."""
        return self.joint_indices(self.base_joints)

    @property
    def arm_idx(self) -> tuple[int, ...]:
        """Indices into q of the manipulator's joints."""
        return self.joint_indices(self.arm_joints)

    @property
    def head_idx(self) -> tuple[int, ...]:
        """Indices into q of the head (camera) joints (empty without a head)."""
        return self.joint_indices(self.head_joints)

    # ---------------------------------------------------------------- kinematics
    def fk(self, q: Float[Array, "*batch nq"], frame: str, *, backend: str | None = None
           ) -> tuple[Float[Array, "*batch 3"], Float[Array, "*batch 3 3"]]:  # fmt: skip
        """World pose of ``frame`` (a site of `frames`, or a body of `body_names` where no site has
        the name: its frame, the URDF link's): ``(p[..., 3], R[..., 3, 3])`` for ``q[..., nq]``."""
        kernel = self._kernel(frame, backend, jacobian=False)
        return self._batched(kernel, q)

    def jacobian(self, q: Float[Array, "*batch nq"], frame: str, *, backend: str | None = None) -> Float[Array, "*batch 6 nv"]:
        """Geometric Jacobian ``J[..., 6, nv]`` of ``frame``: rows (v; w), world axes at the frame."""
        return self.fk_jacobian(q, frame, backend=backend)[2]

    def fk_jacobian(self, q: Float[Array, "*batch nq"], frame: str, *, backend: str | None = None
                    ) -> tuple[Float[Array, "*batch 3"], Float[Array, "*batch 3 3"], Float[Array, "*batch 6 nv"]]:  # fmt: skip
        """``(p, R, J)`` in one pass (the chain evaluator shares the walk)."""
        kernel = self._kernel(frame, backend, jacobian=True)
        return self._batched(kernel, q)

    def _kernel(self, frame: str, backend: str | None, *, jacobian: bool):
        backend = backend or self.backend
        if backend not in BACKENDS:
            raise ValueError(f"unknown backend {backend!r}; choose one of {BACKENDS}")
        chain = self.chain(frame)  # a site, else a body; else UnknownFrameError
        if backend == "chain":
            return chain.fk_jacobian if jacobian else chain.fk
        from joinjax.robots import mjx_backend
        from joinjax.robots.mjx_backend import site_pose, site_pose_jacobian

        m, d0 = self._mjx_handles()
        if isinstance(chain, BodyChain):
            return functools.partial(mjx_backend.body_pose_jacobian if jacobian else mjx_backend.body_pose, m, d0, chain.body)
        site_id = chain.site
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
        try:  # numbers only (text, ragged lists, a mapping: numpy tells, before JAX warns about them)
            if not isinstance(q, jax.Array) and np.asarray(q).dtype.kind not in "biuf":
                raise TypeError(q)
            q = jnp.asarray(q)
        except (TypeError, ValueError, OverflowError):
            raise ShapeError(f"robot {self.name!r} takes q[..., {self.nq}] of numbers ordered as "
                             f"({', '.join(self.joint_names)}); got {type(q).__name__}") from None  # fmt: skip
        if not jnp.issubdtype(q.dtype, jnp.floating):
            q = q.astype(jnp.result_type(float))
        if q.ndim == 0 or q.shape[-1] != self.nq:
            raise ShapeError(
                f"robot {self.name!r} takes q[..., {self.nq}] ordered as ({', '.join(self.joint_names)}); "
                f"got shape {tuple(q.shape)}"
            )
        return q

    def clip(self, q: Float[Array, "*batch nq"]) -> Float[Array, "*batch nq"]:
        """``q`` clipped into the joint limits (unlimited joints untouched)."""
        q = jnp.asarray(q)  # a float64 numpy q is float32 under JAX's default precision
        return jnp.clip(q, jnp.asarray(self.lower, q.dtype), jnp.asarray(self.upper, q.dtype))

    def within_limits(self, q: Float[Array, "*batch nq"], tol: float = 0.0) -> Bool[Array, "*batch"]:
        """True where every joint of ``q[..., nq]`` lies within its limits (+- ``tol``)."""
        q = jnp.asarray(q)  # as in `clip`: no float64 request (and warning) when x64 is off
        lo, hi = jnp.asarray(self.lower, q.dtype), jnp.asarray(self.upper, q.dtype)
        return jnp.all((q >= lo - tol) & (q <= hi + tol), axis=-1)


class _ByIdentity:
    """Static data compared by the identity of its values (numpy arrays have no boolean ==)."""

    __slots__ = ("values",)

    def __init__(self, values: tuple):
        self.values = values

    def __eq__(self, other) -> bool:
        return isinstance(other, _ByIdentity) and len(self.values) == len(other.values) and all(
            a is b for a, b in zip(self.values, other.values)
        )

    def __hash__(self) -> int:
        return hash(tuple(id(v) for v in self.values))


def robot_leaves(cls):
    """Register a frozen dataclass that holds a `Robot` in its ``robot`` field as a pytree: the
    robot is its child (traced when the holder is passed into jit), every other field static
    by identity (the phases' precomputed numpy tables: the same holder object never
    recompiles). For the phase models (`joinjax.base_pose`, `joinjax.grasp`)."""
    names = tuple(f.name for f in dataclasses.fields(cls))
    if "robot" not in names:
        raise TypeError(f"{cls.__name__} has no field 'robot'")
    meta = tuple(n for n in names if n != "robot")

    def flatten(obj):
        return (obj.robot,), _ByIdentity(tuple(getattr(obj, n) for n in meta))

    def unflatten(aux, children):
        return cls(robot=children[0], **dict(zip(meta, aux.values)))

    jax.tree_util.register_pytree_node(cls, flatten, unflatten)
    return cls


@functools.lru_cache(maxsize=16)
def _load(name: str, backend: str, options: tuple) -> Robot:
    spec = REGISTRY[name]
    mj_spec = mujoco.MjSpec.from_file(str(assets_dir() / "robots" / spec.asset))
    if spec.edit is not None:
        spec.edit(mj_spec, **dict(options))
    elif options:
        raise TypeError(f"robot {name!r} takes no load options; got {dict(options)}")
    return Robot.from_model(spec, mj_spec.compile(), backend=backend)


def load_robot(name: str, *, backend: str = "chain", **options) -> Robot:
    """Load a registered robot (``"kinova_gen3"``, ``"stretch3"``, ``"jaco2"`` or ``"tiago"``).

    ``backend`` picks the default kinematics backend ("chain" or "mjx"); ``options`` go to the
    robot's spec edit (``kinova_gen3``: ``tool_offset`` in metres). Loaded robots are cached
    (a bounded cache of the loader, not of the robot's methods).
    """
    if not isinstance(name, str) or name not in REGISTRY:
        raise UnknownRobotError(f"unknown robot {name!r:.60}; registered robots: {', '.join(sorted(REGISTRY))}")
    if backend not in BACKENDS:
        raise RobotSpecError(f"robot {name!r}: unknown backend {backend!r:.40}; choose one of {BACKENDS}")
    spec = REGISTRY[name]
    unknown = sorted(set(options) - set(spec.options))
    if unknown:
        raise UnknownRobotOptionError(f"robot {name!r} takes no load options {unknown}; its options: "
                                      f"{', '.join(spec.options) or 'none'}")  # fmt: skip
    try:
        return _load(name, backend, tuple(sorted(options.items())))
    except JoinError:
        raise
    except (TypeError, ValueError) as err:  # the spec's edit refusing an option's value
        raise RobotSpecError(f"robot {name!r}: load options {options!r:.80}: {err}") from None
