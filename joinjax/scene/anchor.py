"""The anchor grasp of a scene build: the tcp targets (with their jitter; +z the approach, +y the
closing direction, asked of the anchor's tool frame through its `RobotSpec.R_tool_tcp`) and the
anchor IK, batched over seeds and rolls, keeping the nearest converged solution whose arm
penetrates nothing.

A mixin of `joinjax.scene.build._Builder` (``self.cfg``, ``self.rng``, ``self.anchor``,
``self.T_world_part``, ``self.T_world_anchor_base``).
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from joinjax.geometry import wrap_angle
from joinjax.robots import load_robot
from joinjax.robots.ik import solve_ik
from joinjax.scene import _se3
from joinjax.scene.errors import SceneError
from joinjax.scene.labels import ANCHOR_PREFIX
from joinjax.scene.primitives import PENETRATION_TOL
from joinjax.scene.schema import AnchorGrasp

if TYPE_CHECKING:
    from joinjax.scene.world import World

_N_ROLLS = 12  # rolls tried about the approach when the grasp leaves the roll free
_IK_ITERATIONS = 200
_IK_POS_TOL = 1e-3  # m
_IK_ROT_TOL = 1e-2  # rad


class _AnchorGrasp:
    # ------------------------------------------------------------------ anchor grasp
    def anchor_grasp_targets(self, jitter: bool = True) -> list[np.ndarray]:
        """Candidate tcp poses (one per roll) of the anchor grasp, with or without its jitter."""
        g: AnchorGrasp = self.cfg.anchor_grasp
        var = self.cfg.variation.anchor_grasp if jitter else type(self.cfg.variation.anchor_grasp)()
        T_world_part = self.T_world_part[g.object][g.part]
        R_wp = T_world_part[:3, :3] if g.axes == "part" else np.eye(3)
        point = np.asarray(g.point, dtype=np.float64) + self.uniform(var.point, 3)
        approach = R_wp @ np.asarray(g.approach, dtype=np.float64)
        approach /= np.linalg.norm(approach)
        closing = None if g.closing is None else R_wp @ np.asarray(g.closing, dtype=np.float64)
        if self.rng is not None and var.tilt_deg > 0:
            perp = _se3.any_perpendicular(approach)
            axis = _se3.axis_angle_R(approach, self.rng.uniform(0, 2 * np.pi)) @ perp
            tilt = _se3.axis_angle_R(axis, np.radians(self.rng.uniform(0, var.tilt_deg)))
            approach = tilt @ approach
            closing = None if closing is None else tilt @ closing
        roll = np.radians(self.uniform(var.roll_deg))
        R0 = _se3.frame_from_z(approach, closing)
        rolls = [roll] if closing is not None else [roll + 2 * np.pi * k / _N_ROLLS for k in range(_N_ROLLS)]
        p = T_world_part @ np.append(point, 1.0)
        return [_se3.make_T(R0 @ _se3.rot_z(r), p[:3]) for r in rolls]

    def solve_anchor(self, world: World, targets: list[np.ndarray], q_ref=None) -> tuple[np.ndarray, tuple[float, float], int]:
        """(q, (pos_err, rot_err), roll index): the kept anchor IK solution.

        Solutions from the seed ``q_ref`` (default ``anchor_grasp.q_init`` or the Gen3 home)
        come first, nearest first; then those of the other seeds.
        """
        g = self.cfg.anchor_grasp
        robot = self.anchor
        from_scene = q_ref is None and g.q_init is not None  # the scene's own seed: held to the limits
        if q_ref is None:
            q_ref = g.q_init if g.q_init is not None else robot.home
        q_ref = np.asarray(q_ref, dtype=np.float64)
        if q_ref.shape != (robot.nq,):
            raise SceneError(f"anchor_grasp.q_init has {q_ref.size} values; the anchor {robot.name} has {robot.nq} "
                             f"joints ({', '.join(robot.joint_names)})", field="anchor_grasp.q_init")  # fmt: skip
        lower, upper = np.asarray(robot.lower, np.float64), np.asarray(robot.upper, np.float64)
        outside = np.flatnonzero((q_ref < lower - 1e-9) | (q_ref > upper + 1e-9)) if from_scene else ()
        if len(outside):
            i = int(outside[0])
            raise SceneError(f"{q_ref[i]:g} is outside the joint {robot.joint_names[i]!r}'s limits [{lower[i]:g}, {upper[i]:g}]",
                             field=f"anchor_grasp.q_init[{i}]")  # fmt: skip
        seeds = _ik_seeds(q_ref)
        # the Gen3 model's FK is in its own base frame: express the targets there
        T_base_world = np.linalg.inv(self.T_world_anchor_base)
        targets_base = [T_base_world @ T for T in targets]
        if robot.spec.R_tool_tcp is not None:  # the tcp axes asked of the robot's own tool frame
            R_tcp_tool = np.asarray(robot.spec.R_tool_tcp, np.float64).T
            targets_base = [_se3.make_T(T[:3, :3] @ R_tcp_tool, T[:3, 3]) for T in targets_base]
        R = np.stack([T[:3, :3] for T in targets_base] + [targets_base[0][:3, :3]] * (_N_ROLLS - len(targets)))
        p = targets_base[0][:3, 3]
        res = _anchor_ik(robot.name)(jnp.asarray(seeds)[:, None, :], jnp.asarray(p), jnp.asarray(R)[None])
        q = np.asarray(res.q, dtype=np.float64).reshape(-1, robot.nq)
        pos_err = np.asarray(res.pos_err, dtype=np.float64).ravel()
        rot_err = np.asarray(res.rot_err, dtype=np.float64).ravel()
        roll_index = np.tile(np.arange(_N_ROLLS), len(seeds))
        valid = roll_index < len(targets)
        ok = np.asarray(res.converged).ravel() & valid & np.asarray(robot.within_limits(jnp.asarray(q), 1e-9))
        if not ok.any():
            i = int(np.argmin(np.where(valid, pos_err + 0.3 * rot_err, np.inf)))
            joint, p_shoulder, reach = arm_reach(robot.name)
            distance = float(np.linalg.norm(p - p_shoulder))
            if distance > reach:
                verdict = (f"out of the {robot.name}'s reach: move the arm's mount (the scene's wheelchair.anchor_mount, "
                           f"or the robot's RobotSpec.T_mount_base for every scene), the object or the wheelchair")  # fmt: skip
            else:
                verdict = ("within reach, so the asked orientation or the joint limits stop it: change "
                           "anchor_grasp.approach / closing / q_init, or check the robot's RobotSpec.R_tool_tcp")  # fmt: skip
            raise SceneError(
                f"anchor IK failed: the {robot.name} tool frame {robot.tool_frame} cannot reach the grasp of "
                f"{g.object}/{g.part} at {np.round(targets[0][:3, 3], 3).tolist()} (world; "
                f"{np.round(p, 3).tolist()} in the anchor base frame); best residuals over "
                f"{len(seeds)} seeds x {len(targets)} rolls: position {pos_err[i] * 1000:.1f} mm, rotation "
                f"{np.degrees(rot_err[i]):.2f} deg (tolerances {_IK_POS_TOL * 1000:.0f} mm, "
                f"{np.degrees(_IK_ROT_TOL):.2f} deg); the target is {distance:.3f} m from the shoulder ({joint}), "
                f"the reach from it {reach:.3f} m: {verdict}",
                field="anchor_grasp",
            )
        q = _wrap_continuous(q, q_ref, robot)
        seed_index = np.repeat(np.arange(len(seeds)), _N_ROLLS)
        cost = np.linalg.norm(q - q_ref, axis=1) + 10.0 * (seed_index > 0) + 1e3 * ~ok
        collision = ""
        for i in np.argsort(cost):
            if not ok[i]:
                break
            collision = self.anchor_collision(world, q[i])
            if not collision:
                return q[i], (float(pos_err[i]), float(rot_err[i])), int(roll_index[i])
        raise SceneError(
            f"every converged {robot.name} anchor IK solution for {g.object}/{g.part} collides ({int(ok.sum())} tried); "
            f"the nearest to the IK seed: {collision}. Change anchor_grasp.approach / q_init or the layout",
            field="anchor_grasp",
        )

    def anchor_collision(self, world: World, q_anchor: np.ndarray) -> str:
        """'' if the anchor arm at ``q_anchor`` penetrates nothing, else which pair collides."""
        m = world.model
        d = world.scratch(q_anchor=q_anchor)
        held = set(world.objects[self.cfg.anchor_grasp.object].all_geom_ids)
        others = [
            i for i, lab in enumerate(world.geom_labels) if lab.split("/", 1)[0] not in ("floor", "anchor", "complement")
        ]
        roles = self.anchor.spec.collision_geoms
        hand, mount = roles.get("hand", ()), roles.get("mount", ())
        for ga in world.geoms_labelled("anchor"):
            short = m.geom(ga).name[len(ANCHOR_PREFIX) :]
            for gb in others:
                label = world.geom_labels[gb]
                if short in hand and gb in held:
                    continue
                if short in mount and label in ("wheelchair", "user"):
                    continue
                dist = mujoco.mj_geomDistance(m, d, ga, gb, 0.05, None)
                if dist < -PENETRATION_TOL:
                    return f"{m.geom(ga).name} penetrates {m.geom(gb).name} by {-dist * 1000:.1f} mm"
        return ""


#: configurations sampled (uniform in the limits, unlimited joints in [-pi, pi]) for `arm_reach`
_REACH_SAMPLES = 4096


@functools.lru_cache(maxsize=8)
def arm_reach(name: str) -> tuple[str, np.ndarray, float]:
    """(shoulder joint, p_base_shoulder [3], reach [m]) of the registered anchor ``name``.

    The shoulder is the anchor point of the second arm joint at home (base frame); the reach is
    the sampled workspace's radius about it,

        reach = max_k || p_tool(q_k) - p_shoulder(q_k) ||,  q_k ~ U(limits), k < _REACH_SAMPLES

    (C MuJoCo FK, a fixed seed; at most the sum of the link lengths from the shoulder to the
    tool: JACO2 0.985 m, Gen3 1.022 m with its 0.12 m tool).
    """
    robot = load_robot(name)
    m = robot.mj_model
    d = mujoco.MjData(m)
    joint = robot.spec.arm_joints[1]
    j, site = m.joint(joint).id, m.site(robot.tool_frame).id
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    qs = np.random.default_rng(0).uniform(lo, hi, (_REACH_SAMPLES, robot.nq))
    adr = np.asarray(robot.joint_qposadr)
    reach = 0.0
    for q in qs:
        d.qpos[adr] = q
        mujoco.mj_kinematics(m, d)
        reach = max(reach, float(np.linalg.norm(d.site_xpos[site] - d.xanchor[j])))
    d.qpos[adr] = robot.home
    mujoco.mj_kinematics(m, d)
    return joint, d.xanchor[j].copy(), reach


def _ik_seeds(q_ref: np.ndarray) -> np.ndarray:
    """IK seeds around ``q_ref``: itself and the shoulder turned +-0.6 rad and +-1.2 rad."""
    seeds = [q_ref.copy()]
    for dq in (0.6, -0.6, 1.2, -1.2):
        s = q_ref.copy()
        s[0] += dq
        seeds.append(s)
    return np.stack(seeds)


def _wrap_continuous(q: np.ndarray, q_ref: np.ndarray, robot) -> np.ndarray:
    """Continuous (unlimited) joints moved by 2 pi multiples to within pi of ``q_ref``."""
    q = q.copy()
    free = ~np.isfinite(robot.lower)
    q[..., free] = q_ref[free] + wrap_angle(q[..., free] - q_ref[free])
    return q


@functools.lru_cache(maxsize=8)
def _anchor_ik_cached(x64: bool, name: str):
    robot = load_robot(name)

    def solve(q0, p, R):
        return solve_ik(
            robot, robot.tool_frame, p, R, q_init=q0, iterations=_IK_ITERATIONS, pos_tol=_IK_POS_TOL, rot_tol=_IK_ROT_TOL
        )

    return jax.jit(solve)


def _anchor_ik(name: str):
    """The jitted, batched anchor IK of the registered anchor ``name`` (compiled once per precision)."""
    return _anchor_ik_cached(bool(jax.config.jax_enable_x64), name)

