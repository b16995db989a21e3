"""Phase 3 (grasp): candidates around the refined target, two filters, task-conditioned ranking.

Paper Section 4.3. Everything is in the complement's BASE frame B at its Phase-2 pose (origin
on the floor under the base, +x the heading, +z up); `GraspProblem.base_pose` maps results back
to the world.

Candidates (N directions x M rolls, index k = i * M + j)
    a_i   = `joinjax.geometry.fibonacci_sphere`(N)[i]: the APPROACH AXIS, the direction the
            gripper travels while closing in. The grasp frame's x axis (palm -> fingertips)
            is a_i, so before the final approach the gripper sits at p3* - s a_i, s > 0: a_i =
            -z is a top-down grasp, a_i = -y points straight out along the arm (the Stretch's
            arm extends along the base's -y), a_i = +x along the base's heading.
    phi_j = j * roll_range / M, j = 0 .. M-1, roll_range = pi by default: rolls about a_i over
            a HALF turn. The SG3's two fingers are mirror images under a half-turn about the
            approach axis (they swap; their boxes differ by ~1.5 mm), and the grasp centre lies
            on the wrist-roll axis, so phi + pi gives the same Jacobian (the roll column has no
            linear part there) and the same finger volume: a full turn would rank every grasp
            twice. What the half turn gives up is the side of the palm box that carries the
            D405 gripper camera (it sticks out 9 cm on the grasp frame's +z side, 4.7 cm on
            -z): it stays on the "up" side; ``roll_range = 2 pi`` samples both. A fixed open
            hand (TIAGo's Hey5) is one-sided (the object in front of the palm): palm down and
            palm up differ, so it rolls over twice roll_range (`GripperModel.one_sided`).
    T_B_grasp^(k) = (R(a_i, phi_j), p3*), R from `geometry.rotation_from_approach_roll`
            (phi = 0: fingers close horizontally; for the Stretch phi is the wrist-roll angle).

Filters, in order (``removed_by`` codes, see ``FILTERS``)
    1. gripper collision: the simplified SG3 (`GripperModel`: palm box + two finger boxes at
       ``open_width``) against the close-range point cloud, points between the fingers left out;
    2. IK: 6-D damped least squares on the grasp frame over ``virtual_joints`` (default the
       robot's, `RobotSpec.virtual_joints`: for the Stretch the base translating along its
       heading, ``base_x`` of the base frame, within +-0.3 m, as Stretch's own IK does with its
       virtual ``joint_mobile_base_translation``; none for TIAGo, whose 7-DoF arm on a torso
       lift reaches a 6-D pose alone) and the robot's arm joints (the Stretch: lift, arm, wrist
       yaw / pitch / roll), within joint limits, ``n_seeds`` seeds per candidate (the robot's
       optional closed form, `RobotSpec.grasp_seed`: for the Stretch seed 0 the analytic wrist
       solution, the others wrist-yaw offsets; else generic seeds around the Phase-2 reach
       configuration), converged at 5 mm / 0.05 rad. Every robot fact here (joints, tool frame,
       gripper boxes, footprint geoms, tie-break joint) comes from the complement's spec;
    3. base collision: the base footprint (base, mast and head spheres, as Phase 2's footprint
       filter) at q*, i.e. after the virtual base motion, against the body obstacles (the
       virtual base-x may move the base up to 0.3 m from its Phase-2 pose, into a table leg);
    4. arm collision (``arm_collision``, on by default): the arm spheres (the spec's
       ``"grasp_arm"`` collision geoms, `RobotSpec.collision_geoms`: everything of the
       complement but the gripper, checked by filter 1, and the footprint, filter 3; the
       Stretch's lift, arm and wrist) at q* and at q* with the lift joint (`RobotSpec.lift_joint`)
       raised by each of ``arm_check_lifts`` (the arm comes down onto the pre-grasp from the
       travel height; q* alone for a robot without one) and at the pre-grasp ``arm_check_standoff``
       (2 cm) back along the approach (`pregrasp_q`: every approach of the executor passes
       through it; a wrist that clears the world at q* can still meet a neighbour 2 cm back) against the whole known
       world (``GraspProblem.world``: the objects, the target among them, as well as the body
       obstacles), clearance > ``arm_margin``. Phase 2 checks the arm at its reach
       configuration against the body obstacles only (it reaches among the objects), and the
       paper's Phase 3 checks the gripper only; without this, a grasp whose wrist or telescoping
       arm rests on a neighbouring object (a detergent bottle beside a basket's handle) passes
       every filter and fails on the way in. It runs only on the candidates that pass filters
       1-3 (`joinjax.batching.map_where`, ``ARM_CHUNK`` at a time; ~2-4 % of the default 256):
       elsewhere ``arm_clearance`` is NaN;
    5. rollout (``rollout`` on; off in the paper's JOIN, on in ``join_plus``): the task motion
       (``GraspProblem.task_motion``: K world motions M_k of the grasp frame, T_ref,k = M_k T*,
       from `joinjax.task_motion.TaskMotion.world_motions`, here in the base frame) is rolled
       forward from q* by a weighted resolved rate over the IK's joints,
           dq = W^-1 J^T (J W^-1 J^T + lambda I)^-1 e,   W = diag(``rollout_joint_cost``),
       ``rollout_iterations`` steps per waypoint, clipped to the joint limits (the virtual base
       joints to ``rollout_virtual_limits``, by default none: as in execution, the base may drive
       as far along its heading as the footprint check lets it, not only the IK's +-0.3 m); a waypoint whose
       tracking error stays above ``rollout_pos_tol`` / ``rollout_rot_tol`` (a joint ran out)
       or whose base footprint meets the body obstacles ends the rollout. The candidate is
       removed unless every main waypoint is reached; ``rollout_completion`` keeps the fraction
       of main waypoints reached and ``rollout_base_travel`` the virtual base motion (m). The
       runway sigma below is the paper's one-step, first-order version of this test.

Effect of the base column on w_dir: with the default virtual base-x, J has the base's
translation along its heading as a column, so ||J_p^T d_v|| counts the base's ability to move
along d_v as much as the arm's: a grasp can score well for a linear task because the BASE would
carry the motion, which the executor (and the real Stretch, whose base is slow and imprecise)
makes expensive. ``virtual_joints = ()`` leaves the base out of the ranking and the IK.

Ranking (paper eqs. (5)-(8), `joinjax.scores`), at each candidate's q*:
    J = [J_p; J_r] = Jacobian of link_grasp_center (LOCAL_WORLD_ALIGNED, i.e. base axes at the
        grasp centre) over the IK's columns: ``virtual_joints`` then lift, arm, wrist yaw,
        pitch, roll (6 columns by default; the base is part of the Stretch's manipulator);
    w_dir_v = ||J_p^T d_v||, w_dir_w = ||J_r^T d_w||, w_cmb = beta_v w_dir_v + beta_w w_dir_w;
    sigma = tanh(Delta_limit / t): qdot = J^T (J J^T + lambda^2 I)^-1 [beta_v d_v; beta_w d_w],
        Delta_limit the first time a joint of J hits its limit; a virtual base joint's limits
        are how far the base can travel along it from the Phase-2 pose before its footprint
        meets a body obstacle (``base_runway``, sampled every ``base_runway_step`` within
        ``virtual_limits``, the same for every candidate): a table leg 10 cm behind the base is
        a joint limit 10 cm away. With ``base_runway`` off they have none (the base can keep
        driving; the +-0.3 m only bounds the IK), as before;
    w_task = w_cmb * sigma; best = argmax over feasible candidates (infeasible: score -inf), ties
        within ``TIE_TOL`` broken toward the wrist roll nearest mid-range.

Every candidate keeps its place (masked, never dropped), and each filter runs on the candidates
the ones before it kept: filter 1 on all of them; filters 2, 3 and 5 and the ranking (`grasp_stage`)
on those filter 1 keeps (~10-35 % of the default 256: most approach directions put a finger or
the palm into the object or its support), ``ik_chunk`` at a time (`joinjax.batching.map_where`),
NaN (``ik_converged`` False) elsewhere; filter 4 on those 1-3 keep. Every verdict, count and the
choice are those of evaluating every filter on every candidate (``ik_chunk`` = 0 does that, and
fills in the values the earlier filters made moot). The betas, directions, target, point cloud
and base pose are traced, so new tasks and scenes of the same bucket sizes never recompile.
`GraspPlanner` is the host entry point (one jit, typed error); `solve_grasp` is the pure core
for callers that jit a larger pipeline (the end-to-end planner).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from joinjax import geometry, scores
from joinjax.batching import map_where
from joinjax.collision import CollisionWorld, RobotSpheres, robot_world_distance
from joinjax.config_checks import check_grasp_config
from joinjax.errors import JoinError, ShapeError
from joinjax.robots.chain import quat_to_mat
from joinjax.robots.description import GripperGeometry
from joinjax.robots.ik import IKConfig, ik_one, so3_log, spd_solve, spread_seeds
from joinjax.robots.robot import Robot, robot_leaves

#: codes of ``removed_by`` (0 = feasible), in the order the filters run
FILTERS = ("feasible", "gripper_collision", "ik", "base_collision", "arm_collision", "rollout")

#: relative w_task difference below which two candidates tie (float32 noise is ~1e-7)
TIE_TOL = 1e-6


class NoFeasibleGrasp(JoinError):
    """No grasp candidate passed every filter; ``counts`` maps each filter to how many it removed."""

    def __init__(self, message: str, counts: dict[str, int]):
        super().__init__(message)
        self.counts = counts


# ----------------------------------------------------------------------------- configuration


@dataclass(frozen=True)
class GraspConfig:
    """Settings of Phase 3. Shape-setting fields (counts, bucket, joint sets) recompile when
    changed; the task (betas, directions) is a traced input of `GraspProblem`.

    Each field's ``#:`` comment says what it is (its one home: ``planner=default`` of the Hydra
    configs is these defaults, `joinjax.planner.PlannerConfig`).
    """

    #: N approach directions (a Fibonacci sphere) ...
    n_directions: int = 64
    #: ... times M rolls per direction, j * roll_range / M (the module docstring says why a
    #: half turn)
    n_rolls: int = 4
    #: rad: the span of the rolls of a ``"parallel"`` gripper (its fingers swap under a half
    #: turn, the module docstring says why); a ``"fixed_hand"`` is one-sided (palm down and palm
    #: up are different grasps) and rolls over twice this span (`GripperModel.one_sided`)
    roll_range: float = math.pi
    #: IK seeds per candidate
    n_seeds: int = 4
    #: the close-range point cloud is padded (or cropped and subsampled) to this many points
    point_bucket: int = 4096
    #: m: gap between the finger boxes' inner faces at the grasp centre (the URDF's fixed
    #: fingers touch; they are opened about their URDF pivots to this width)
    open_width: float = 0.10
    #: m: clearance added to every gripper box
    collision_margin: float = 0.005
    #: points tolerated inside the gripper (depth outliers) before a candidate counts as colliding
    max_colliding_points: int = 0
    #: base joints of the base frame the IK may move; None: the complement's own
    #: (`RobotSpec.virtual_joints`: ``[base_x]`` for the Stretch, none for TIAGo), resolved by
    #: `for_robot`
    virtual_joints: tuple[str, ...] | None = None
    #: bounds (m or rad) of ``virtual_joints``, one (lo, hi) each; None: the complement's (the
    #: Stretch's base_x within [-0.3, 0.3] m)
    virtual_limits: tuple[tuple[float, float], ...] | None = None
    #: DLS iterations of the grasp IK (see `joinjax.robots.ik`)
    ik_iterations: int = 12
    #: DLS iterations from the generic seeds of a robot without a closed-form grasp seed
    #: (`RobotSpec.grasp_seed`)
    fallback_ik_iterations: int = 40
    #: DLS damping of the grasp IK
    ik_damping: float = 1e-2
    #: candidates per step of filters 2, 3 and 5 and the ranking (IK, w_task, base at q*,
    #: rollout: `grasp_stage`), which run only on the candidates filter 1 keeps
    #: (`joinjax.batching.map_where`; any value: the same result there); 0: on every candidate
    #: in one vmap (the values filter 1 makes moot are then filled in too)
    ik_chunk: int = 32
    #: m/rad: weight of the orientation error in the grasp IK
    rot_weight: float = 0.3
    #: m: position convergence of the grasp IK
    pos_tol: float = 5e-3
    #: rad: orientation convergence of the grasp IK
    rot_tol: float = 5e-2
    #: s: sigma's time scale, sigma = tanh(Delta_limit / runway_t)
    runway_t: float = scores.RUNWAY_T
    #: lambda of sigma's damped pseudo-inverse
    runway_damping: float = 1e-3
    #: m: clearance of the base footprint at q* and along the rollout
    base_margin: float = 0.02
    #: the virtual joints' runway limits from the base's free travel (module docstring, Ranking)
    base_runway: bool = True
    #: m, rad: the step at which the base's free travel is sampled
    base_runway_step: float = 0.025
    #: filter 4: the complement's grasp_arm geoms (the Stretch's lift, arm, wrist) at q* and
    #: raised vs everything known (beyond the paper; module docstring)
    arm_collision: bool = True
    #: m: filter 4's clearance
    arm_margin: float = 0.0
    #: m: the offsets of the robot's lift joint (`RobotSpec.lift_joint`) above q* filter 4 also checks
    arm_check_lifts: tuple[float, ...] = (0.0, 0.1, 0.2)
    #: m: filter 4 also checks the pre-grasp this far back along the approach (`pregrasp_q`; the
    #: executor's closest standoff, `joinjax.evaluation.execution.ExecutionConfig.standoffs`,
    #: which every approach passes through); 0: not checked
    arm_check_standoff: float = 0.02
    #: filter 5: roll the task motion forward from every feasible q* (module docstring;
    #: `joinjax.task_motion.TaskMotion.for_rollout`); the method ``join_plus`` turns it on
    rollout: bool = False
    #: K waypoints of the rollout
    rollout_steps: int = 32
    #: resolved-rate iterations per waypoint
    rollout_iterations: int = 3
    #: per-joint cost of the rollout's resolved rate (the virtual joints, then the robot's arm
    #: joints); None: the robot's `RobotSpec.task_joint_cost`
    rollout_joint_cost: tuple[float, ...] | None = None
    #: damping of the rollout's resolved rate
    rollout_damping: float = 1e-4
    #: m: the rollout's position tracking tolerance
    rollout_pos_tol: float = 0.01
    #: rad: the rollout's orientation tracking tolerance
    rollout_rot_tol: float = math.radians(3.0)
    #: rad: the first turn a grasp must manage of a main rotation that allows regrasps
    rollout_regrasp_span: float = math.radians(90.0)
    #: bounds of the virtual joints during the rollout (None: unbounded, the footprint check and
    #: the floor stop the base, as in `joinjax.evaluation.execution`); ``virtual_limits`` bound
    #: the IK's reach to the grasp only
    rollout_virtual_limits: tuple[tuple[float, float], ...] | None = None

    def __post_init__(self):
        check_grasp_config(self)  # every range, naming the field as the Hydra tree does (planner.grasp.runway_t)
        if min(self.n_directions, self.n_rolls, self.n_seeds, self.point_bucket, self.fallback_ik_iterations) < 1:
            raise ValueError("GraspConfig: n_directions, n_rolls, n_seeds, point_bucket and fallback_ik_iterations must be >= 1")
        if self.virtual_joints is None and self.virtual_limits is not None:
            raise ValueError(f"GraspConfig.virtual_limits {self.virtual_limits} given without virtual_joints: name the joints "
                             "they bound, or leave both null for the robot's own")  # fmt: skip
        if self.virtual_joints is not None:
            if len(set(self.virtual_joints)) != len(self.virtual_joints):
                raise ValueError(f"GraspConfig.virtual_joints must be distinct; got {self.virtual_joints}")
            if self.virtual_limits is not None and len(self.virtual_limits) != len(self.virtual_joints):
                raise ValueError(
                    f"GraspConfig: {len(self.virtual_joints)} virtual_joints {self.virtual_joints} but "
                    f"{len(self.virtual_limits)} virtual_limits"
                )
        if any(lo > hi for lo, hi in self.virtual_limits or ()):
            raise ValueError(f"GraspConfig.virtual_limits need lower <= upper; got {self.virtual_limits}")
        if not 0.0 < self.open_width < 0.2 or self.collision_margin < 0:
            raise ValueError("GraspConfig: open_width must be in (0, 0.2) m and collision_margin >= 0")
        if self.rollout_virtual_limits is not None and (
            (self.virtual_joints is not None and len(self.rollout_virtual_limits) != len(self.virtual_joints))
            or any(lo > hi for lo, hi in self.rollout_virtual_limits)
        ):
            raise ValueError(
                f"GraspConfig.rollout_virtual_limits needs one (lower <= upper) pair per virtual joint "
                f"{self.virtual_joints}, or null for none; got {self.rollout_virtual_limits}"
            )
        if self.rollout_steps < 1 or self.rollout_iterations < 1:
            raise ValueError("GraspConfig: rollout_steps and rollout_iterations must be >= 1")
        if self.rollout_joint_cost is not None and min(self.rollout_joint_cost) <= 0:
            raise ValueError(f"GraspConfig.rollout_joint_cost must be positive; got {self.rollout_joint_cost}")
        if not self.arm_check_lifts or min(self.arm_check_lifts) < 0 or self.arm_margin < 0:
            raise ValueError(f"GraspConfig: arm_check_lifts needs >= 1 non-negative lift offsets (m) and arm_margin "
                             f">= 0; got {self.arm_check_lifts}, {self.arm_margin}")  # fmt: skip
        if not 0.0 <= self.arm_check_standoff <= 0.2:
            raise ValueError(f"GraspConfig.arm_check_standoff must be in [0, 0.2] m (0: off); got {self.arm_check_standoff}")
        if isinstance(self.ik_chunk, bool) or int(self.ik_chunk) != self.ik_chunk or self.ik_chunk < 0:
            raise ValueError(f"GraspConfig.ik_chunk must be an integer >= 0 (candidates per step of filters 2, 3, 5 and the "
                             f"ranking; 0: every candidate in one vmap), got {self.ik_chunk!r}")  # fmt: skip
        if min(self.base_margin, self.rollout_damping, self.rollout_pos_tol, self.rollout_rot_tol) < 0:
            raise ValueError("GraspConfig: base_margin, rollout_damping and the rollout tolerances must be >= 0")

    def for_robot(self, spec) -> "GraspConfig":
        """This config with the robot's defaults filled in (`joinjax.robots.spec.RobotSpec`):
        ``virtual_joints`` / ``virtual_limits`` None become the spec's; a virtual joint given
        without limits takes the spec's limits for it. Checks what needs the robot: the virtual
        joints are its base joints, the rollout's per-joint costs match virtual + arm joints."""
        spec_limits = dict(zip(spec.virtual_joints, spec.virtual_limits))
        joints = tuple(spec.virtual_joints if self.virtual_joints is None else self.virtual_joints)
        bad = [j for j in joints if j not in spec.base_joints]
        if bad:
            raise ValueError(f"GraspConfig.virtual_joints must be distinct names of {spec.name}'s base joints "
                             f"{spec.base_joints}; got {joints}")  # fmt: skip
        if self.virtual_limits is not None:
            limits = tuple(tuple(float(v) for v in pair) for pair in self.virtual_limits)
        else:
            missing = [j for j in joints if j not in spec_limits]
            if missing:
                raise ValueError(f"GraspConfig.virtual_limits: {spec.name} has no default limits for virtual joints "
                                 f"{missing}; give virtual_limits, one (lower, upper) pair per virtual joint")  # fmt: skip
            limits = tuple(tuple(spec_limits[j]) for j in joints)
        out = replace(self, virtual_joints=joints, virtual_limits=limits)
        if out.rollout_virtual_limits is not None and len(out.rollout_virtual_limits) != len(joints):
            raise ValueError(f"GraspConfig.rollout_virtual_limits needs one (lower <= upper) pair per virtual joint "
                             f"{joints}, or null for none; got {out.rollout_virtual_limits}")  # fmt: skip
        n_active = len(joints) + len(spec.arm_joints)
        if out.rollout_joint_cost is not None and len(out.rollout_joint_cost) != n_active:
            raise ValueError(
                f"GraspConfig.rollout_joint_cost needs {n_active} positive costs (virtual joints "
                f"{joints} then {spec.arm_joints}); got {out.rollout_joint_cost}"
            )
        if out.rollout_joint_cost is None:
            missing = [j for j in joints + tuple(spec.arm_joints) if j not in spec.task_joint_cost]
            if missing:
                raise ValueError(f"robot spec {spec.name!r} has no task_joint_cost for {missing}; give "
                                 "GraspConfig.rollout_joint_cost or add them to the spec")  # fmt: skip
        return out

    def joint_cost(self, spec) -> tuple[float, ...]:
        """The rollout's per-joint cost (virtual joints then the robot's arm joints) of a resolved config."""
        if self.rollout_joint_cost is not None:
            return tuple(float(c) for c in self.rollout_joint_cost)
        return tuple(float(spec.task_joint_cost[j]) for j in self.virtual_joints + tuple(spec.arm_joints))

    @property
    def n_candidates(self) -> int:
        return self.n_directions * self.n_rolls


# ----------------------------------------------------------------------------- gripper model


@dataclass(frozen=True)
class GripperModel:
    """A robot's simplified gripper (the Stretch's SG3, the JACO2's two fingers, TIAGo's open
    Hey5 hand) in its grasp-frame coordinates, static numpy (from its `GripperGeometry`).

    Boxes (palm, left finger, right finger): ``center[3, 3]``, ``rot[3, 3, 3]`` (R_grasp_box),
    ``half[3, 3]``. The grasp region (points there are the object between the fingers, not a
    collision) is where both ``inner_normal[f] . p > inner_offset[f]`` (inside both fingers'
    inner faces) with ``region_x[0] <= p_x <= region_x[1]`` (palm front to fingertips) and
    ``|p_z| <= region_half_z`` (the fingers' height); a ``"fixed_hand"`` has none (``region_x``
    = (inf, -inf)): every point in any of its boxes collides, and its tool frame is the point
    in front of the palm the object occupies (TIAGo's grasp_center). ``radius``: every box lies
    inside this distance of the grasp centre (points farther away can never collide).
    """

    center: np.ndarray
    rot: np.ndarray
    half: np.ndarray
    inner_normal: np.ndarray  # [2, 3]
    inner_offset: np.ndarray  # [2]
    region_x: tuple[float, float]
    region_half_z: float
    open_angle: tuple[float, float]  # rad, rotation of (left, right) about +z (left > 0 opens)
    radius: float
    #: a fixed hand: one-sided (the object in front of the palm), so the candidates roll over
    #: twice `GraspConfig.roll_range` (palm down and palm up differ); a parallel gripper's
    #: mirror-image fingers make half a turn enough
    one_sided: bool = False

    @staticmethod
    def from_model(mj_model, open_width: float = 0.10, frame: str | None = None,
                   gripper: GripperGeometry | None = None) -> "GripperModel":  # fmt: skip
        """Read the gripper's boxes (`GripperGeometry`: palm, left finger, right finger; for the
        Stretch col_gripper / col_finger_left / col_finger_right, fixed to the site's body at the
        URDF's frozen finger joints) off the MJCF, express them in ``frame`` (default the
        geometry's) and, for a ``"parallel"`` gripper, turn each finger about its pivot until the
        inner faces at the grasp centre are ``open_width`` apart (a ``"fixed_hand"`` stays as
        modelled). ``gripper`` None: the registered robot's whose geoms the model has
        (`gripper_of`)."""
        gripper = gripper_of(mj_model) if gripper is None else gripper
        frame = gripper.frame if frame is None else frame
        if len(gripper.palm) != 1 or len(gripper.fingers) != 2:
            raise ValueError(f"GripperGeometry {gripper.geoms}: Phase 3's model is one palm box and two finger boxes")
        site = mj_model.site(frame)
        R_b_g, p_b_g = quat_to_mat(site.quat), np.asarray(site.pos, np.float64)
        center, rot, half = [], [], []
        for name in gripper.geoms:
            g = mj_model.geom(name)
            if int(g.bodyid[0]) != int(site.bodyid[0]) or int(g.type[0]) != mujoco.mjtGeom.mjGEOM_BOX:
                raise ValueError(f"gripper geom {name!r} must be a box on the body of site {frame!r}")
            center.append(R_b_g.T @ (np.asarray(g.pos, np.float64) - p_b_g))
            rot.append(R_b_g.T @ quat_to_mat(g.quat))
            half.append(np.asarray(g.size, np.float64))
        center, rot, half = np.array(center), np.array(rot), np.array(half)

        angles = [0.0, 0.0]
        axis = np.asarray(gripper.pivot_axis, np.float64)
        for f, side in ((1, 1.0), (2, -1.0)) if gripper.kind == "parallel" else ():  # left (+y) opens with +angle, right with -angle
            pivot = np.asarray(gripper.finger_pivots, np.float64)[f - 1]

            def intercept(alpha, f=f, side=side, pivot=pivot):
                c, R = _turn(center[f], rot[f], pivot, side * alpha, axis)
                n, o = _inner_face(c, R, half[f])
                return o / n[1]  # y where the inner face crosses the grasp frame's x = 0 (z = 0)

            lo, hi = -0.5, 1.2
            for _ in range(80):  # bisection: intercept grows monotonically as the finger opens
                mid = 0.5 * (lo + hi)
                if side * intercept(mid) < open_width / 2:
                    lo = mid
                else:
                    hi = mid
            alpha = 0.5 * (lo + hi)
            center[f], rot[f] = _turn(center[f], rot[f], pivot, side * alpha, axis)
            angles[f - 1] = side * alpha

        normals, offsets = zip(*(_inner_face(center[f], rot[f], half[f]) for f in (1, 2)))
        corners = _corners(center, rot, half)  # [3, 8, 3]
        # a fixed open hand (TIAGo's Hey5) has no region between opposed finger faces: its
        # thumb and fingers lie in the palm's plane and the object sits in front of the palm,
        # clear of every box (the tool frame is put there); a point in any box collides
        region_x = (float(corners[0, :, 0].max()), float(corners[1:, :, 0].max())) if gripper.kind == "parallel" else (math.inf, -math.inf)
        return GripperModel(
            center=center,
            rot=rot,
            half=half,
            inner_normal=np.array(normals),
            inner_offset=np.array(offsets),
            region_x=region_x,
            region_half_z=float(np.abs(corners[1:, :, 2]).max()),
            open_angle=(float(angles[0]), float(angles[1])),
            radius=float(np.linalg.norm(corners, axis=-1).max()),
            one_sided=gripper.kind == "fixed_hand",
        )


def gripper_of(mj_model) -> GripperGeometry:
    """The `GripperGeometry` of the registered robot whose gripper geoms ``mj_model`` has (a
    `ValueError` naming the robots tried when none or several fit)."""
    from joinjax.robots.robot import REGISTRY

    names = {mj_model.geom(g).name for g in range(mj_model.ngeom)}
    fits = [s for s in REGISTRY.values() if s.gripper is not None and set(s.gripper.geoms) <= names]
    if len(fits) != 1:
        raise ValueError(f"cannot tell the model's gripper: {len(fits)} registered grippers fit "
                         f"({[s.name for s in fits] or [s.name for s in REGISTRY.values() if s.gripper]}); pass gripper=")  # fmt: skip
    return fits[0].gripper


def _turn(c, R, pivot, angle, axis=(0.0, 0.0, 1.0)):
    """Box (c, R) turned by ``angle`` about ``axis`` through ``pivot`` (host-side numpy)."""
    if tuple(axis) == (0.0, 0.0, 1.0):
        Rz = Rotation.from_rotvec([0.0, 0.0, angle]).as_matrix()  # host-side: static geometry, no eager JAX
    else:
        Rz = Rotation.from_rotvec(np.asarray(axis, np.float64) * angle).as_matrix()
    return pivot + Rz @ (c - pivot), Rz @ R


def _inner_face(c, R, h):
    """(n, o): the finger box face pointing at the grasp frame's x axis, as n . p = o, n inward."""
    inward = np.array([0.0, -np.sign(c[1]), 0.0])
    k = int(np.argmax(np.abs(R.T @ inward)))
    n = R[:, k] * np.sign(R[:, k] @ inward)
    return n, float(n @ c + h[k])


def _corners(center, rot, half):
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], np.float64)
    return center[:, None, :] + np.einsum("bij,bkj->bki", rot, signs[None] * half[:, None, :])


def gripper_collision(gripper: GripperModel, margin, R_B_grasp, p_B_grasp, points, valid):
    """Count of valid points colliding with the gripper at pose (R_B_grasp, p_B_grasp), one candidate.

        p_g = R_B_grasp^T (p - p_B_grasp)                        (point in grasp coordinates)
        in_box(b) = all_i |R_b^T (p_g - c_b)|_i <= h_b,i + margin
        colliding = valid & (in_box(palm) | ((in_box(left) | in_box(right)) & ~between))

    ``between`` is the grasp region of `GripperModel` (the object the fingers close on). Returns
    an int32 count; vmap over candidates (points[P, 3] and valid[P] are shared).
    """
    dtype = points.dtype
    R_box = jnp.asarray(gripper.rot, dtype)
    c = jnp.asarray(gripper.center, dtype)
    n = jnp.asarray(gripper.inner_normal, dtype)
    # every coordinate the test needs is affine in the point: one [P, 3] x [3, 14] product
    # (grasp coordinates, the three boxes' coordinates, the two inner-face normals)
    M = jnp.concatenate([R_B_grasp, *(R_B_grasp @ R_box[b] for b in range(3)), R_B_grasp @ n.T], axis=1)
    const = jnp.concatenate([jnp.zeros(3, dtype), *(c[b] @ R_box[b] for b in range(3)), jnp.zeros(2, dtype)])
    Y = points @ M - (p_B_grasp @ M + const)
    p_g = Y[:, 0:3]
    h = jnp.asarray(gripper.half, dtype) + margin
    inside = [jnp.all(jnp.abs(Y[:, 3 + 3 * b : 6 + 3 * b]) <= h[b], axis=-1) for b in range(3)]
    between = (
        jnp.all(Y[:, 12:14] > jnp.asarray(gripper.inner_offset, dtype), axis=-1)
        & (p_g[:, 0] >= gripper.region_x[0])
        & (p_g[:, 0] <= gripper.region_x[1])
        & (jnp.abs(p_g[:, 2]) <= gripper.region_half_z)
    )
    colliding = valid & (inside[0] | ((inside[1] | inside[2]) & ~between))
    return jnp.sum(colliding, dtype=jnp.int32)


#: the rollout's completion at which a candidate counts as having finished the task motion
ROLLOUT_COMPLETE = 1.0 - 1e-6

#: candidates per step of `gripper_collision_counts`' loop: a [chunk, P, 14] working set stays
#: in cache, where one vmap over every candidate streams [K, P, 14] through memory (and on CPU
#: page-faults that much fresh memory on every call)
COLLIDE_CHUNK = 8
#: candidates per step of the arm-clearance loop of `solve_grasp` (the same reason: spheres x
#: the world's primitives x the checked lifts, per candidate), which runs on the candidates that
#: pass filters 1-3 only
ARM_CHUNK = 16


def chunked_vmap(fn, xs, chunk: int):
    """``jax.vmap(fn)(xs)`` computed ``chunk`` rows at a time (`jax.lax.map` over chunks of the
    vmap; ``xs`` a pytree of arrays with one leading axis K, padded to a multiple of ``chunk``
    with copies of row 0, the padding dropped): the same per-row kernel with a working set of
    ``chunk`` rows instead of K."""
    k = jax.tree.leaves(xs)[0].shape[0]
    pad = -k % chunk
    grow = lambda x: jnp.concatenate([x, jnp.broadcast_to(x[:1], (pad,) + x.shape[1:])]) if pad else x  # noqa: E731
    xs = jax.tree.map(lambda x: grow(x).reshape((-1, chunk) + x.shape[1:]), xs)
    out = jax.lax.map(jax.vmap(fn), xs)
    return jax.tree.map(lambda y: y.reshape((-1,) + y.shape[2:])[:k], out)


def gripper_collision_counts(gripper: GripperModel, margin, R_B_grasp, p_B_grasp, points, valid, chunk: int = COLLIDE_CHUNK):
    """`gripper_collision` of every candidate, R_B_grasp[K, 3, 3] and p_B_grasp[K, 3] (or [3],
    shared), ``chunk`` candidates at a time (`chunked_vmap`): counts[K], int32, each equal to the
    one-candidate kernel's."""
    p_B_grasp = jnp.broadcast_to(p_B_grasp, (R_B_grasp.shape[0], 3))
    one = lambda rp: gripper_collision(gripper, margin, rp[0], rp[1], points, valid)  # noqa: E731
    return chunked_vmap(one, (R_B_grasp, p_B_grasp), chunk)


# ----------------------------------------------------------------------------- problem / result


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class GraspProblem:
    """The traced inputs of Phase 3, in the complement's base frame B at its Phase-2 pose."""

    p_base_target: jax.Array  # [3] p3*
    d_base_linear: jax.Array  # [3] d_v (unit, or 0 when beta_v = 0)
    d_base_angular: jax.Array  # [3] d_w (unit, or 0 when beta_w = 0)
    betas: jax.Array  # [2] (beta_v, beta_w)
    points: jax.Array  # [P, 3] close-range point cloud, base frame, padded to the bucket
    valid: jax.Array  # [P] bool
    base_pose: jax.Array  # [3] (x, y, theta) of B in the world (the Phase-2 result)
    q_nominal: jax.Array  # [nq] values of the joints Phase 3 does not solve (head); base / arm ignored
    obstacles: CollisionWorld  # world frame: what the base footprint must clear (body obstacles)
    world: CollisionWorld  # world frame: everything known (objects too), what the arm must clear (filter 4)
    task_motion: jax.Array  # [K, 4, 4] base-frame motions of the grasp frame (identity: none)
    task_main: jax.Array  # [K] bool: waypoints of the main motion


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class GraspResult:
    """Every candidate's pose, filters and scores, plus the argmax. K = N * M, k = i * M + j."""

    T_base_grasp: jax.Array  # [K, 4, 4]
    approach: jax.Array  # [K, 3] a_i (base frame)
    roll: jax.Array  # [K] phi_j
    n_colliding: jax.Array  # [K] int32 points inside the gripper
    collision: jax.Array  # [K] bool
    ik_converged: jax.Array  # [K] bool
    pos_err: jax.Array  # [K] m
    rot_err: jax.Array  # [K] rad
    q_star: jax.Array  # [K, nq] world configuration (base joints: the base after the virtual motion)
    q_star_base: jax.Array  # [K, nq] the same in B (base joints = the virtual joints' values)
    w_dir_v: jax.Array  # [K]
    w_dir_w: jax.Array  # [K]
    w_cmb: jax.Array  # [K]
    sigma: jax.Array  # [K]
    w_task: jax.Array  # [K] w_cmb * sigma (NaN where filter 1 removed the candidate, as every field of filters 2-5 and the ranking: `GraspStage`)
    score: jax.Array  # [K] w_task, -inf where infeasible
    removed_by: jax.Array  # [K] int32 index into FILTERS
    base_clearance: jax.Array  # [K] m, base footprint at q* to the body obstacles
    arm_clearance: jax.Array  # [K] m, lift / arm / wrist at q* (and raised) to the world (+inf when off; NaN where filter 1, 2 or 3 removed the candidate)
    rollout_completion: jax.Array  # [K] fraction of the main waypoints reached (1 when the rollout is off; NaN where filter 1 removed the candidate, with it on)
    rollout_base_travel: jax.Array  # [K] m of virtual base motion during the rollout
    best: jax.Array  # [] index of the selected grasp (0 when nothing is feasible)
    feasible_count: jax.Array  # []

    @property
    def best_T_base_grasp(self):
        return self.T_base_grasp[self.best]

    @property
    def best_q(self):
        return self.q_star[self.best]

    def counts(self) -> dict[str, int]:
        """How many candidates each filter removed (and how many survived, as ``feasible``)."""
        removed = np.asarray(self.removed_by)
        return {name: int(np.sum(removed == i)) for i, name in enumerate(FILTERS)}


# ----------------------------------------------------------------------------- static model


@robot_leaves
@dataclass(frozen=True, eq=False)
class GraspModel:
    """The complement's data of the kernels: a pytree whose child is the robot (traced when
    passed into jit); the precomputed tables, all read off the robot's spec, are static by
    identity (`joinjax.robots.robot.robot_leaves`)."""

    robot: Robot
    gripper: GripperModel
    active: np.ndarray  # q indices the IK moves: virtual joints then the arm joints
    lower: np.ndarray  # [nq] IK bounds (virtual joints bounded, other base joints pinned at 0)
    upper: np.ndarray
    runway_lower: np.ndarray  # [n_active] limits the runway sees (virtual joints unlimited)
    runway_upper: np.ndarray
    footprint: RobotSpheres | None = None  # the spec's footprint spheres (filters 3 and 5)
    arm: RobotSpheres | None = None  # the spec's "grasp_arm" spheres: lift / arm / wrist of the Stretch (filter 4)
    joint_cost: tuple = ()  # rollout cost of each active joint
    #: q indices and frames, looked up by name in `grasp_model` (no defaults: no literal index)
    base_idx: tuple = field(kw_only=True)
    roll_idx: int | None = field(kw_only=True)  # the tie-break joint (`RobotSpec.grasp_roll_joint`)
    grasp_frame: str = field(kw_only=True)
    seed: object | None = field(kw_only=True)  # `RobotSpec.grasp_seed`'s object, or None (generic seeds)
    lift_idx: int | None = field(kw_only=True)  # `RobotSpec.lift_joint` (filter 4 raises it), or None


def grasp_model(robot, cfg: GraspConfig = GraspConfig()) -> GraspModel:
    """The static part of Phase 3 for the complement ``robot`` under ``cfg`` (resolved with
    `GraspConfig.for_robot`)."""
    spec = robot.spec
    cfg = cfg.for_robot(spec)
    if spec.gripper is None:
        raise ValueError(f"robot {robot.name!r} has no gripper geometry (RobotSpec.gripper): it cannot be Phase 3's complement")
    base_joints, arm_joints = tuple(robot.base_joints), tuple(robot.arm_joints)
    idx = {name: robot.joint_index(name) for name in base_joints + arm_joints}
    virtual = [idx[j] for j in cfg.virtual_joints]
    arm = [idx[j] for j in arm_joints]
    lower, upper = np.array(robot.lower, np.float64), np.array(robot.upper, np.float64)
    for name in base_joints:  # the base frame: base joints at 0 unless virtual
        lower[idx[name]] = upper[idx[name]] = 0.0
    for name, (lo, hi) in zip(cfg.virtual_joints, cfg.virtual_limits):
        lower[idx[name]], upper[idx[name]] = lo, hi
    active = np.array(virtual + arm, int)
    rl, ru = np.array(robot.lower, np.float64)[active], np.array(robot.upper, np.float64)[active]
    rl[: len(virtual)], ru[: len(virtual)] = -np.inf, np.inf
    return GraspModel(
        robot=robot,
        gripper=GripperModel.from_model(robot.mj_model, cfg.open_width, robot.tool_frame, gripper=spec.gripper),
        active=active,
        lower=lower,
        upper=upper,
        runway_lower=rl,
        runway_upper=ru,
        footprint=RobotSpheres.from_model(robot.mj_model, spec.geoms("footprint")),
        arm=RobotSpheres.from_model(robot.mj_model, spec.geoms("grasp_arm")),
        joint_cost=cfg.joint_cost(spec),
        base_idx=tuple(idx[j] for j in base_joints),
        roll_idx=None if spec.grasp_roll_joint is None else robot.joint_index(spec.grasp_roll_joint),
        grasp_frame=robot.tool_frame,
        seed=None if spec.grasp_seed is None else spec.grasp_seed(robot),
        lift_idx=None if spec.lift_joint is None else robot.joint_index(spec.lift_joint),
    )


# ----------------------------------------------------------------------------- candidates


def grasp_candidates(p_base_target, cfg: GraspConfig, one_sided: bool = False):
    """(R_base_grasp[K, 3, 3], approach[K, 3], roll[K]) for K = N * M, index k = i * M + j;
    phi_j = j * span / M, span = ``roll_range`` (twice that for a ``one_sided`` gripper,
    `GripperModel.one_sided`)."""
    dtype = p_base_target.dtype
    a = geometry.fibonacci_sphere(cfg.n_directions, dtype)
    span = cfg.roll_range * (2.0 if one_sided else 1.0)
    phi = jnp.arange(cfg.n_rolls, dtype=dtype) * (span / cfg.n_rolls)
    a_k = jnp.repeat(a, cfg.n_rolls, axis=0)
    phi_k = jnp.tile(phi, cfg.n_directions)
    return geometry.rotation_from_approach_roll(a_k, phi_k), a_k, phi_k


# ----------------------------------------------------------------------------- IK


def _seeds(model: GraspModel, cfg: GraspConfig, q_base, a, phi, p_target):
    """[n_seeds, nq] IK seeds for one candidate: the robot's closed form where its spec has one
    (`RobotSpec.grasp_seed`; the Stretch's wrist, `joinjax.robots.stretch3.WristGraspSeed`),
    else the generic `joinjax.robots.ik.spread_seeds` over the IK's joints from ``q_base`` (the
    Phase-2 reach configuration in the base frame: the tool already on p*)."""
    dtype = q_base.dtype
    lower, upper = jnp.asarray(model.lower, dtype), jnp.asarray(model.upper, dtype)
    if model.seed is not None:
        return model.seed.seeds(model.robot, q_base, a, phi, p_target, lower, upper, cfg.n_seeds)
    q0 = jnp.clip(q_base, lower, upper)
    return jnp.clip(spread_seeds(q0, model.active, lower, upper, cfg.n_seeds), lower, upper)


def _ik_one(model: GraspModel, cfg: GraspConfig, q0, p_target, R_target):
    """6-D damped least squares on the grasp frame from one seed (`joinjax.robots.ik`), with the
    base frame's bounds on the virtual joints; also the Jacobian at the solution. From a closed-form
    seed ``ik_iterations`` steps, from generic seeds ``fallback_ik_iterations``."""
    iterations = cfg.ik_iterations if model.seed is not None else cfg.fallback_ik_iterations
    ik_cfg = IKConfig(iterations=iterations, damping=cfg.ik_damping, rot_weight=cfg.rot_weight,
                      pos_tol=cfg.pos_tol, rot_tol=cfg.rot_tol)  # fmt: skip
    r = ik_one(model.robot, model.grasp_frame, model.active, q0, p_target, R_target, ik_cfg, lower=model.lower, upper=model.upper)
    _, _, J = model.robot.chain(model.grasp_frame).fk_jacobian(r.q)
    return r.q, r.pos_err, r.rot_err, J


# ----------------------------------------------------------------------------- ranking


def rank_grasp(J, q_active, d_linear, d_angular, betas, runway_lower, runway_upper, t=scores.RUNWAY_T, damping=1e-3):
    """(w_dir_v, w_dir_w, w_cmb, sigma, w_task) of one grasp (paper eqs. (5)-(8)).

    ``J[6, n]`` (linear rows first) and the directions in the same frame (the base frame), of
    any length: their unit directions d^ = `scores.unit_direction` (d) are used (0: none);
    ``q_active[n]`` and the runway limits belong to J's columns (inf: never binds). A direction
    given as None is absent (a zero vector: its terms are 0, as in `scores.combined_manipulability`).

        w_dir_v = ||J_p^T d^_v||, w_dir_w = ||J_r^T d^_w||, w_cmb = beta_v w_dir_v + beta_w w_dir_w,
        sigma = runway_penalty(q, J, [beta_v d^_v; beta_w d^_w]), w_task = w_cmb sigma
    """
    bv, bw = betas[0], betas[1]
    d_linear, d_angular = (jnp.zeros(3, J.dtype) if d is None else d for d in (d_linear, d_angular))
    w_v = scores.directional_manipulability(J[:3], d_linear)
    w_w = scores.directional_manipulability(J[3:], d_angular)
    w_cmb = scores.combined_manipulability(J, d_linear, d_angular, bv, bw)
    twist = jnp.concatenate([bv * scores.unit_direction(d_linear), bw * scores.unit_direction(d_angular)])
    sigma = scores.runway_penalty(q_active, J, twist, runway_lower, runway_upper, t=t, damping=damping)
    return w_v, w_w, w_cmb, sigma, scores.task_score(w_cmb, sigma)


# ----------------------------------------------------------------------------- the kernel


class GraspStage(NamedTuple):
    """Filters 2, 3 and 5 and the ranking of ONE candidate (`grasp_stage`; filter 4 too unless
    deferred); over the candidates of `solve_grasp`, where filter 1 removed the candidate
    (``ik_chunk`` > 0): NaN, ``converged`` False, and the values of a filter that is off (d_arm
    +inf, completion 1 and travel 0 without the rollout), `_moot`."""

    converged: jax.Array  # [] bool, filter 2
    pos_err: jax.Array  # [] m
    rot_err: jax.Array  # [] rad
    q: jax.Array  # [nq] q* in the base frame
    w_v: jax.Array
    w_w: jax.Array
    w_cmb: jax.Array
    sigma: jax.Array
    w_task: jax.Array
    d_base: jax.Array  # filter 3
    d_arm: jax.Array  # filter 4 (+inf when off or deferred)
    completion: jax.Array  # filter 5 (1 when off)
    travel: jax.Array


def grasp_stage(model: GraspModel, cfg: GraspConfig, problem: GraspProblem, q_base, R_target, a, phi,
                runway_lower=None, runway_upper=None, defer_arm: bool = False) -> GraspStage:  # fmt: skip
    """Filters 2-5 and the ranking of ONE candidate (filter 1, the gripper against the cloud, is
    `gripper_collision`): IK, w_dir / sigma / w_task at q*, the base at q*, the arm (``defer_arm``:
    left to the caller, d_arm = inf: `solve_grasp` runs `arm_clearance` in chunks), the rollout."""
    p_target = problem.p_base_target
    dtype = p_target.dtype
    runway_lower = jnp.asarray(model.runway_lower, dtype) if runway_lower is None else runway_lower
    runway_upper = jnp.asarray(model.runway_upper, dtype) if runway_upper is None else runway_upper

    # 2. IK from every seed, keep the best (converged first, then smallest error)
    seeds = _seeds(model, cfg, q_base, a, phi, p_target)
    q, pos_err, rot_err, J = jax.vmap(lambda q0: _ik_one(model, cfg, q0, p_target, R_target))(seeds)
    converged = (pos_err <= cfg.pos_tol) & (rot_err <= cfg.rot_tol)
    s = jnp.argmin(pos_err + cfg.rot_weight * rot_err + jnp.where(converged, 0.0, 1e3))
    q, pos_err, rot_err, J, converged = q[s], pos_err[s], rot_err[s], J[s], converged[s]

    # ranking at q* (base frame: the base joints of q are the virtual motion from the Phase-2 pose)
    Ja = J[:, model.active]
    w_v, w_w, w_cmb, sigma, w_task = rank_grasp(
        Ja,
        q[model.active],
        problem.d_base_linear,  # made unit in rank_grasp (once: normalising twice moves float32 ulps)
        problem.d_base_angular,
        problem.betas.astype(dtype),
        runway_lower,
        runway_upper,
        t=cfg.runway_t,
        damping=cfg.runway_damping,
    )

    # 3. the base at q* (the virtual base motion included)
    d_base = base_clearance(model, problem, q)

    # 4. the arm at q* and above it
    if cfg.arm_collision and not defer_arm:
        d_arm = arm_clearance(model, cfg, problem, q)
    else:
        d_arm = jnp.full((), jnp.inf, dtype)

    # 5. the task motion, rolled forward from q*
    if cfg.rollout:
        completion, travel = rollout(model, cfg, problem, q)
    else:
        completion, travel = jnp.ones((), dtype), jnp.zeros((), dtype)
    return GraspStage(converged, pos_err, rot_err, q, w_v, w_w, w_cmb, sigma, w_task, d_base, d_arm, completion, travel)


def _moot(cfg: GraspConfig, n: int, nq: int, dtype) -> GraspStage:
    """What `solve_grasp` reports for the ``n`` candidates where filter 1 removed one: NaN and
    False for what would have been computed; a filter that is off keeps its constants (d_arm
    +inf: filter 4 is `solve_grasp`'s own; completion 1 and travel 0 without the rollout). Built
    from the shapes `grasp_stage` gives ([n], q [n, nq]) rather than by tracing the stage for
    them (a second trace of the phase's largest function when it is compiled)."""
    nan = jnp.full((n,), jnp.nan, dtype)
    rollout_off = not cfg.rollout
    return GraspStage(
        converged=jnp.zeros((n,), bool), pos_err=nan, rot_err=nan, q=jnp.full((n, nq), jnp.nan, dtype),
        w_v=nan, w_w=nan, w_cmb=nan, sigma=nan, w_task=nan, d_base=nan, d_arm=jnp.full((n,), jnp.inf, dtype),
        completion=jnp.ones((n,), dtype) if rollout_off else nan, travel=jnp.zeros((n,), dtype) if rollout_off else nan,
    )  # fmt: skip


def removed_by_code(cfg: GraspConfig, collision, converged, d_base, d_arm, completion):
    """The index into `FILTERS` of the first filter that removes a candidate (0: feasible): the
    gripper collides, the IK did not converge, d_base <= ``base_margin``, d_arm <= ``arm_margin``,
    the rollout's completion < 1."""
    base_ok, arm_ok, rollout_ok = d_base > cfg.base_margin, d_arm > cfg.arm_margin, completion >= ROLLOUT_COMPLETE
    return jnp.where(collision, 1, jnp.where(~converged, 2, jnp.where(~base_ok, 3, jnp.where(~arm_ok, 4,
                     jnp.where(~rollout_ok, 5, 0))))).astype(jnp.int32)  # fmt: skip


def base_travel_limits(model: GraspModel, cfg: GraspConfig, problem: GraspProblem, q_base):
    """([n_virtual], [n_virtual]) the free interval of each virtual base joint around 0 (others at
    0): sampled every ``base_runway_step`` within ``virtual_limits``; the bound is the nearest
    sample on each side whose footprint clearance is <= ``base_margin`` (or the virtual limit)."""
    dtype = q_base.dtype
    lows, highs = [], []
    for j, (lo, hi) in enumerate(cfg.virtual_limits):
        n = max(2, int(math.ceil((hi - lo) / cfg.base_runway_step)) + 1)
        v = jnp.linspace(lo, hi, n, dtype=dtype)
        idx = model.active[j]
        d = jax.vmap(lambda x: base_clearance(model, problem, q_base.at[idx].set(x)))(v)
        blocked = d <= cfg.base_margin
        lows.append(jnp.max(jnp.where(blocked & (v < 0), v, lo)))
        highs.append(jnp.min(jnp.where(blocked & (v > 0), v, hi)))
    return jnp.stack(lows), jnp.stack(highs)


def _world_q(model: GraspModel, problem: GraspProblem, q_b):
    """The world configuration of a base-frame one (base joints composed with the Phase-2 pose)."""
    bi = jnp.asarray(model.base_idx)
    return q_b.at[bi].set(geometry.compose_planar(problem.base_pose.astype(q_b.dtype), q_b[bi]))


def base_clearance(model: GraspModel, problem: GraspProblem, q_b):
    """Signed clearance (m) of the base footprint at the base-frame configuration ``q_b`` to the
    body obstacles (world frame), one candidate."""
    q_w = _world_q(model, problem, q_b)
    p_bodies, R_bodies = model.robot.tree.poses(q_w)
    fp = model.footprint
    d, _ = robot_world_distance(fp.world_spheres(p_bodies, R_bodies), jnp.asarray(fp.radius, q_b.dtype), problem.obstacles)
    return d


def pregrasp_q(model: GraspModel, cfg: GraspConfig, q_b):
    """The pre-grasp of one candidate: ``q_b`` with its grasp frame moved ``arm_check_standoff``
    back along the approach (the frame's x axis), the orientation held, by one weighted
    resolved-rate step over the IK's joints (the task motion's costs W and damping):

        dq_a = W^-1 J_a^T (J_a W^-1 J_a^T + lambda I)^-1 [-s x_grasp; 0],   clipped to the limits

    (the Stretch's six columns are square: base-x, lift and arm carry the translation, the
    wrist holds still, as in `joinjax.evaluation.task_joints.pregrasp`)."""
    dtype = q_b.dtype
    _, R, J = model.robot.chain(model.grasp_frame).fk_jacobian(q_b)
    active = jnp.asarray(model.active)
    w_inv = 1.0 / jnp.asarray(model.joint_cost, dtype)
    e = jnp.concatenate([-cfg.arm_check_standoff * R[:, 0], jnp.zeros(3, dtype)])
    Ja = J[:, active]
    dq = w_inv * (Ja.T @ spd_solve((Ja * w_inv) @ Ja.T + cfg.rollout_damping * jnp.eye(6, dtype=dtype), e))
    return jnp.clip(q_b.at[active].add(dq), jnp.asarray(model.lower, dtype), jnp.asarray(model.upper, dtype))


def arm_clearance(model: GraspModel, cfg: GraspConfig, problem: GraspProblem, q_b):
    """Signed clearance (m) of the arm spheres (the spec's ``"grasp_arm"`` collision geoms: the
    Stretch's lift, arm and wrist) to everything known (``problem.world``), the minimum over
    q_b, q_b with the lift joint (`RobotSpec.lift_joint`) raised by each of ``arm_check_lifts``
    (clipped at its upper limit) and the pre-grasp `pregrasp_q` (``arm_check_standoff`` > 0):
    filter 4, one candidate. A robot without a lift joint is checked at q_b (and the pre-grasp).

        d_arm = min( min_{dz in lifts} min_{s, o} d(sphere_s(q_b + dz e_lift), o),
                     min_{s, o} d(sphere_s(q_pre), o) )
    """
    dtype = q_b.dtype
    arm = model.arm

    def at(q):
        p_bodies, R_bodies = model.robot.tree.poses(_world_q(model, problem, q))
        d, _ = robot_world_distance(arm.world_spheres(p_bodies, R_bodies), jnp.asarray(arm.radius, dtype), problem.world)
        return d

    if model.lift_idx is None:
        qs = q_b[None]
    else:
        lift, top = model.lift_idx, jnp.asarray(model.upper[model.lift_idx], dtype)
        qs = jax.vmap(lambda dz: q_b.at[lift].set(jnp.minimum(q_b[lift] + dz, top)))(jnp.asarray(cfg.arm_check_lifts, dtype))
    if cfg.arm_check_standoff > 0:
        qs = jnp.concatenate([qs, pregrasp_q(model, cfg, q_b)[None]])
    return jnp.min(jax.vmap(at)(qs))


def rollout(model: GraspModel, cfg: GraspConfig, problem: GraspProblem, q_star):
    """(completion, base travel) of the task motion rolled forward from ``q_star`` (base frame),
    one candidate; filter 5 of the module docstring.

        T_ref,k = M_k T(q*);  e = [p_ref - p; log(R_ref R^T)];
        dq_a = W^-1 J_a^T (J_a W^-1 J_a^T + lambda I)^-1 e,  q <- clip(q + dq_a)

    A waypoint counts when, after ``rollout_iterations`` steps, |e_p| <= ``rollout_pos_tol``,
    |e_r| <= ``rollout_rot_tol`` and the base footprint clears the body obstacles by
    ``base_margin``; the first waypoint that does not count ends the rollout.
    """
    dtype = q_star.dtype
    kernel = model.robot.chain(model.grasp_frame).fk_jacobian
    active = jnp.asarray(model.active)
    lower, upper = jnp.asarray(model.lower, dtype), jnp.asarray(model.upper, dtype)
    w_inv = 1.0 / jnp.asarray(model.joint_cost, dtype)
    n_virtual = len(cfg.virtual_joints)
    if n_virtual:  # the IK's +-0.3 m bound the reach, not the task: the base drives while the footprint is clear
        limits = cfg.rollout_virtual_limits or ((-jnp.inf, jnp.inf),) * n_virtual
        vi = active[:n_virtual]
        lower = lower.at[vi].set(jnp.asarray([lo for lo, _ in limits], dtype))
        upper = upper.at[vi].set(jnp.asarray([hi for _, hi in limits], dtype))
    p0, R0, _ = kernel(q_star)
    T0 = geometry.se3(R0, p0)
    eye6 = jnp.eye(6, dtype=dtype)

    def error(q, T_ref):
        p, R, J = kernel(q)
        return jnp.concatenate([T_ref[:3, 3] - p, so3_log(T_ref[:3, :3] @ R.T)]), J

    def waypoint(carry, xs):
        q, alive, n_main, travel = carry
        M, is_main = xs
        T_ref = M.astype(dtype) @ T0

        def iterate(_, q):
            e, J = error(q, T_ref)
            Ja = J[:, active]
            dq = w_inv * (Ja.T @ spd_solve((Ja * w_inv) @ Ja.T + cfg.rollout_damping * eye6, e))
            return jnp.clip(q.at[active].add(dq), lower, upper)

        q_new = jax.lax.fori_loop(0, cfg.rollout_iterations, iterate, q)
        e, _ = error(q_new, T_ref)
        tracked = (jnp.linalg.norm(e[:3]) <= cfg.rollout_pos_tol) & (jnp.linalg.norm(e[3:]) <= cfg.rollout_rot_tol)
        clear = base_clearance(model, problem, q_new) > cfg.base_margin
        alive_new = alive & tracked & clear
        moved = jnp.sum(jnp.abs(q_new[active[:n_virtual]] - q[active[:n_virtual]])) if n_virtual else jnp.zeros((), dtype)
        travel = travel + jnp.where(alive_new, moved, 0.0)
        n_main = n_main + (alive_new & is_main)
        return (jnp.where(alive_new, q_new, q), alive_new, n_main, travel), None

    init = (q_star, jnp.ones((), bool), jnp.zeros((), jnp.int32), jnp.zeros((), dtype))
    (_, _, n_main, travel), _ = jax.lax.scan(waypoint, init, (problem.task_motion, problem.task_main))
    total = jnp.sum(problem.task_main)
    completion = jnp.where(total > 0, n_main / jnp.maximum(total, 1), 1.0).astype(dtype)
    return completion, travel


def solve_grasp(model: GraspModel, cfg: GraspConfig, problem: GraspProblem) -> GraspResult:
    """Generate every candidate, filter each until a filter removes it, rank the survivors of
    filter 1 (module docstring; pure JAX; jit with ``model`` and ``cfg`` static). ``best`` is 0
    when nothing is feasible."""
    dtype = problem.p_base_target.dtype
    R, a, phi = grasp_candidates(problem.p_base_target, cfg, model.gripper.one_sided)
    bi = jnp.asarray(model.base_idx)
    q_base = problem.q_nominal.astype(dtype).at[bi].set(0.0)
    rl, ru = jnp.asarray(model.runway_lower, dtype), jnp.asarray(model.runway_upper, dtype)
    n_virtual = len(cfg.virtual_joints)
    if cfg.base_runway and n_virtual:
        lo, hi = base_travel_limits(model, cfg, problem, q_base)
        rl, ru = rl.at[:n_virtual].set(lo), ru.at[:n_virtual].set(hi)
    # 1. the gripper-vs-cloud counts in chunks of candidates (the largest working set of the phase)
    n_col = gripper_collision_counts(model.gripper, cfg.collision_margin, R, problem.p_base_target, problem.points, problem.valid)
    collision = n_col > cfg.max_colliding_points
    # 2-5 where filter 1 passes (~10-35 % of the default 256), ``ik_chunk`` at a time
    stage = lambda row: grasp_stage(model, cfg, problem, q_base, *row, rl, ru, defer_arm=True)  # noqa: E731
    if cfg.ik_chunk:
        fill = _moot(cfg, R.shape[0], q_base.shape[0], dtype)
        st = map_where(stage, ~collision, (R, a, phi), fill, cfg.ik_chunk)
    else:
        st = jax.vmap(stage)((R, a, phi))
    converged, pos_err, rot_err, q_b, d_base, d_arm, done = st.converged, st.pos_err, st.rot_err, st.q, st.d_base, st.d_arm, st.completion
    if cfg.arm_collision:  # filter 4 where 1-3 pass, a chunk of candidates at a time (its working set is the phase's largest)
        survive = ~collision & converged & (d_base > cfg.base_margin)
        d_arm = map_where(lambda q: arm_clearance(model, cfg, problem, q), survive, q_b,
                          jnp.full(q_b.shape[:1], jnp.nan, dtype), ARM_CHUNK)  # fmt: skip
    removed_by = removed_by_code(cfg, collision, converged, d_base, d_arm, done)
    w_v, w_w, w_cmb, sigma, w_task, travel = st.w_v, st.w_w, st.w_cmb, st.sigma, st.w_task, st.travel
    q_world = q_b.at[:, bi].set(geometry.compose_planar(problem.base_pose.astype(dtype), q_b[:, bi]))
    feasible = removed_by == 0
    score = jnp.where(feasible, w_task, -jnp.inf)
    # ties (the M rolls of one direction often score alike: the roll column has no linear part
    # and the roll joint rarely binds) go to the wrist roll nearest the middle of its range, so
    # float noise never picks the roll
    top = jnp.max(score)
    near = jnp.isfinite(score) & (score >= top - TIE_TOL * jnp.maximum(1.0, jnp.abs(top)))
    if model.roll_idx is not None:
        roll_mid = 0.5 * (model.upper[model.roll_idx] + model.lower[model.roll_idx])
        best = jnp.argmin(jnp.where(near, jnp.abs(q_b[:, model.roll_idx] - roll_mid), jnp.inf))
    else:  # no tie-break joint: the first of the tied candidates
        best = jnp.argmax(near)
    return GraspResult(
        T_base_grasp=geometry.se3(R, problem.p_base_target),
        approach=a, roll=phi, n_colliding=n_col, collision=collision, ik_converged=converged,
        pos_err=pos_err, rot_err=rot_err, q_star=q_world, q_star_base=q_b,
        w_dir_v=w_v, w_dir_w=w_w, w_cmb=w_cmb, sigma=sigma, w_task=w_task, score=score,
        removed_by=removed_by, base_clearance=d_base, arm_clearance=d_arm, rollout_completion=done, rollout_base_travel=travel,
        best=best, feasible_count=jnp.sum(feasible),
    )  # fmt: skip


# ----------------------------------------------------------------------------- host side


def even_stride(n: int, bucket: int) -> np.ndarray:
    """Indices [bucket] of the deterministic even-stride subsample of ``n > bucket`` items that
    `pad_points` keeps: round(i (n - 1) / (bucket - 1)), i = 0 .. bucket - 1 (first and last
    kept; the first alone for a bucket of 1)."""
    return np.linspace(0, n - 1, bucket).round().astype(int)


def pad_points(points, bucket: int, center=None, radius: float | None = None):
    """(points[bucket, 3], valid[bucket]) as float64 numpy: points within ``radius`` of ``center``
    (all, when either is None), non-finite rows dropped, then a deterministic even-stride
    subsample if more than ``bucket`` remain, zero-padded with valid = False."""
    pts = np.asarray(points, np.float64).reshape(-1, 3)
    if center is not None and radius is not None:
        with np.errstate(invalid="ignore"):  # a non-finite row's distance is NaN or inf: not kept
            keep = np.flatnonzero(np.linalg.norm(pts - np.asarray(center, np.float64), axis=1) <= radius)
    else:
        keep = np.flatnonzero(np.all(np.isfinite(pts), axis=1))
    if len(keep) > bucket:
        keep = keep[even_stride(len(keep), bucket)]
    pts = pts[keep]  # one gather
    out = np.zeros((bucket, 3))
    valid = np.zeros(bucket, bool)
    out[: len(pts)], valid[: len(pts)] = pts, True
    return out, valid


class GraspPlanner:
    """Phase 3 behind one compiled function: ``planner.solve(problem) -> GraspResult``.

    Compiled once per (config, point bucket, dtype); target, directions, betas, point cloud and
    base pose are traced. ``plan`` raises `NoFeasibleGrasp` when nothing survives.
    """

    def __init__(self, robot, cfg: GraspConfig = GraspConfig()):
        self.robot = robot
        self.cfg = cfg.for_robot(robot.spec)  # virtual joints and limits: the robot's unless given
        self.model = grasp_model(robot, self.cfg)
        # a function object of its own: jit's cache (and `_cache_size`, the planner's compile count)
        # is per function object, shared by every jit of the same function
        self._solve = jax.jit(functools.partial(solve_grasp), static_argnums=1)

    @property
    def crop_radius(self) -> float:
        """m around p3* that `make_problem` keeps of the cloud: the gripper's bounding radius plus
        the collision margin on a box corner (sqrt(3) x margin); no farther point can touch it."""
        return float(self.model.gripper.radius + self.cfg.collision_margin * math.sqrt(3.0))

    def solve(self, problem: GraspProblem) -> GraspResult:
        if problem.points.shape != (self.cfg.point_bucket, 3) or problem.valid.shape != (self.cfg.point_bucket,):
            raise ShapeError(
                f"GraspProblem.points must be [{self.cfg.point_bucket}, 3] with valid [{self.cfg.point_bucket}] "
                f"(GraspConfig.point_bucket); got {problem.points.shape} / {problem.valid.shape}: build it with "
                "GraspPlanner.make_problem"
            )
        return self._solve(self.model, self.cfg, problem)

    def plan(self, problem: GraspProblem) -> GraspResult:
        """`solve`, then raise `NoFeasibleGrasp` (with per-filter counts) if nothing survived."""
        result = self.solve(problem)
        if int(result.feasible_count) == 0:
            counts = result.counts()
            c = self.cfg
            detail = ", ".join(f"{k}: {v}" for k, v in counts.items() if k != "feasible")
            n_pts = int(np.sum(np.asarray(problem.valid)))
            raise NoFeasibleGrasp(
                f"no feasible grasp among {c.n_candidates} candidates ({c.n_directions} approach directions x "
                f"{c.n_rolls} rolls, {c.n_seeds} IK seeds each, {n_pts} cloud points, open width {c.open_width} m, "
                f"virtual joints {c.virtual_joints} within {c.virtual_limits}); removed by {detail}. "
                "If gripper_collision dominates, the target may sit in clutter or the cloud may hold the "
                f"gripper itself; if ik dominates, p3* is out of the {self.robot.name}'s reach from this base pose "
                "(re-run Phase 2, or widen virtual_limits)",
                counts,
            )
        return result

    def make_problem(self, p_base_target, d_base_linear, d_base_angular, points, *, motion_type: str | None = None,
                     betas=None, valid=None, base_pose=(0.0, 0.0, 0.0), q_nominal=None, obstacles=None,
                     world=None, task_motion=None, task_main=None) -> GraspProblem:  # fmt: skip
        """A `GraspProblem` from host arrays, checked (float dtype of JAX's default).

        Give ``motion_type`` (a key of `scores.MOTION_BETAS`) or ``betas`` (beta_v, beta_w). A
        direction whose beta is > 0 must be finite and non-zero (else `AnnotationError` naming
        it); it is normalised; one whose beta is 0 may be anything and is zeroed. ``points``
        [P, 3] (base frame; ``valid`` [P] optional) are cropped to the gripper's reach around
        p3* and padded / subsampled to ``point_bucket`` (`pad_points`). ``obstacles``: a
        `CollisionWorld` (world frame) the base footprint must clear (default: none), padded
        by the caller to a fixed bucket; ``world``: everything known (world frame, padded; the
        objects too), what the arm must clear (filter 4; default: ``obstacles``);
        ``task_motion`` [K, 4, 4] base-frame motions of the grasp frame with ``task_main`` [K]
        (default: identity waypoints, all main), K = ``rollout_steps``.
        """
        from joinjax.vlm.errors import AnnotationError

        f = jnp.result_type(float)
        world = obstacles if world is None else world
        if (motion_type is None) == (betas is None):
            raise ValueError("make_problem: give exactly one of motion_type and betas")
        if motion_type is not None:
            if motion_type not in scores.MOTION_BETAS:
                raise AnnotationError("motion_type", f"one of {sorted(scores.MOTION_BETAS)}", motion_type)
            betas = scores.MOTION_BETAS[motion_type]
        betas = np.asarray(betas, np.float64)
        if betas.shape != (2,) or not np.all(np.isfinite(betas)) or np.any(betas < 0):
            raise ValueError(f"betas must be two finite non-negative numbers, got {betas}")
        dirs = []
        for name, d, beta in (("d_linear", d_base_linear, betas[0]), ("d_angular", d_base_angular, betas[1])):
            d = None if d is None else np.asarray(d, np.float64)
            if beta > 0:
                if d is None or d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) < 1e-9:
                    raise AnnotationError(name, f"a finite non-zero 3-vector (beta = {beta:g} needs it)", d)
                d = d / np.linalg.norm(d)
            else:
                d = np.zeros(3)
            dirs.append(d)
        p = _checked(np.asarray(p_base_target, np.float64), (3,), "p_base_target")
        pts = np.asarray(points, np.float64).reshape(-1, 3)
        if valid is not None:
            pts = pts[np.asarray(valid, bool).reshape(-1)]
        pts, ok = pad_points(pts, self.cfg.point_bucket, center=p, radius=self.crop_radius)
        q_nominal = self.robot.home if q_nominal is None else q_nominal
        K = self.cfg.rollout_steps
        if task_motion is None:
            task_motion = np.broadcast_to(np.eye(4), (K, 4, 4))
        # host (numpy) arrays of JAX's float dtype: jit moves them in its one dispatch
        return GraspProblem(
            p_base_target=np.array(p, f),
            d_base_linear=np.array(dirs[0], f),
            d_base_angular=np.array(dirs[1], f),
            betas=np.array(betas, f),
            points=np.array(pts, f),
            valid=np.array(ok),
            base_pose=np.array(_checked(np.asarray(base_pose, np.float64), (3,), "base_pose"), f),
            q_nominal=np.array(_checked(np.asarray(q_nominal, np.float64), (self.robot.nq,), "q_nominal"), f),
            obstacles=_cast_world(CollisionWorld.empty().padded(1, 1) if obstacles is None else obstacles, f),
            world=_cast_world(CollisionWorld.empty().padded(1, 1) if world is None else world, f),
            task_motion=np.array(_checked(np.asarray(task_motion, np.float64), (K, 4, 4), "task_motion"), f),
            task_main=np.array(np.ones(K, bool) if task_main is None else np.asarray(task_main, bool).reshape(K)),
        )


def _cast_world(world: CollisionWorld, f) -> CollisionWorld:
    return jax.tree.map(lambda a: np.array(a, f) if np.issubdtype(np.asarray(a).dtype, np.floating) else np.array(a), world)


def _checked(a, shape, name):
    if a.shape != shape:
        raise ShapeError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} has non-finite values: {a}")
    return a
