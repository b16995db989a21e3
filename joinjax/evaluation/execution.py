"""Kinematic execution of a proposed grasp in the scene's MuJoCo model, with collision checks.

The stages (in the order of `joinjax.hardware.execute.plan_commands` on the robot; every step of
every stage is checked against the scene, `joinjax.evaluation.sim`):

1. drive (`drive`): at the summon pose the lift rises to the travel height (the pre-grasp
   height, or higher so the grasp centre is ``travel_clearance`` (0.25 m) above the table top),
   then the base drives to the Phase-2 pose along the shortest path through the floor's
   rotation-safe free space (`joinjax.free_space`, built from the scene's body obstacles
   once per simulator, the same map as Phase 2's ``drive`` filter): turn to face each
   waypoint, translate, and at the goal turn in place to its heading; every 2 cm and 2
   degrees is checked against the whole scene (the target included). A goal outside the
   start's free component, or a path that collides (the raised arm meeting something the map
   leaves out), fails the drive.
2. reach: the wrist turns to q*'s angles (arm retracted), the arm extends and the base
   translates along its heading to the pre-grasp configuration q_pre (still at the travel
   height), then the lift moves to q_pre's. q_pre is ``standoff`` back from the grasp along
   the approach axis, solved on the three prismatic motions (base forward, lift, arm); the
   gripper is open (its finger boxes at the Phase-3 opening). When this or the approach
   collides, the next of ``standoffs`` (0.10, 0.05, 0.02 m) is tried.
3. approach: q_pre -> q* along the approach axis. The fingers may touch the target PART (they
   close on it: a kinematic model cannot let the part centre itself between them), the palm
   only within the last ``near_target`` (2 cm); anything else is a collision.
4. grasp: the grasped (object, part) is the part nearest the grasp centre at q* (MuJoCo's FK),
   if within ``contact_tol`` (2 cm); it must be the scene's target part. The gripper closes;
   the carried geoms (`joinjax.evaluation.tasks`) follow the grasp frame.
5. task motion: resolved-rate tracking of the task program (`joinjax.evaluation.tasks`), step
   by step (5 mm / 1.5 degrees), weighted as the Stretch's own IK weighs its joints:
   q <- q + W^-1 J^T (J W^-1 J^T + damping I)^-1 e (three iterations a step), J the grasp
   frame's Jacobian over base forward, lift, arm, wrist yaw, pitch and roll, W =
   diag(``joint_cost``) (default `joinjax.robots.stretch3.TASK_JOINT_COST`: the base's
   translation 10, lift and arm 1, wrist 0.5), clipped to the joint limits; the base's travel
   during the task is recorded (``task_base_travel``); a step whose tracking error stays above ``track_pos_tol`` /
   ``track_rot_tol`` means a joint ran out (a limit, or a singularity); a rotation task then
   regrasps (`joinjax.evaluation.tasks`), any other task stops there.

Anything that goes wrong is an outcome (``stage`` and ``reason`` of `ExecutionResult`), never an
exception.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from joinjax import free_space as fs
from joinjax.geometry import wrap_angle
from joinjax.robots import stretch3
from joinjax.scene.oracle import point_geom_distance
from joinjax.settings import from_mapping
from joinjax.evaluation.kinematics import rotation_vector
from joinjax.evaluation.sim import ARM, BASE_X, BASE_Y, BASE_YAW, LIFT, PITCH, ROLL, YAW, KinematicSim
from joinjax.evaluation.tasks import Segment, TaskSpec, build_task, task_kind

__all__ = [
    "ExecutionConfig",
    "ExecutionResult",
    "DriveResult",
    "drive",
    "execute",
    "grasped_part",
    "pregrasp",
    "point_geom_distance",
]

_ACTIVE = (LIFT, ARM, YAW, PITCH, ROLL)  # with the base's forward motion in front


@dataclasses.dataclass(frozen=True)
class ExecutionConfig:
    """Execution settings (metres, radians unless named in degrees)."""

    standoffs: tuple[float, ...] = (0.10, 0.05, 0.02)
    joint_step: float = 0.01  # m per path step (prismatic joints, base translation)
    angle_step_deg: float = 2.0  # per path step (revolute joints, base rotation)
    task_step: float = 0.005  # m per resolved-rate step
    task_angle_step_deg: float = 1.5
    track_pos_tol: float = 0.01
    track_rot_tol_deg: float = 3.0
    damping: float = 1e-4
    contact_tol: float = 0.02
    near_target: float = 0.02
    penetration_tol: float = 0.003
    max_regrasps: int = 12
    min_regrasp_gain_deg: float = 10.0
    travel_clearance: float = 0.25  # m: the grasp centre above the table top while travelling
    #: cost of base forward, lift, arm, wrist yaw, pitch, roll in the task's resolved rate
    joint_cost: tuple[float, ...] = tuple(stretch3.TASK_JOINT_COST[j] for j in (
        "base_x", "joint_lift", "joint_arm", "joint_wrist_yaw", "joint_wrist_pitch", "joint_wrist_roll"))  # fmt: skip
    free_space: fs.FreeSpaceConfig = dataclasses.field(default_factory=fs.FreeSpaceConfig)

    def __post_init__(self):
        if len(self.joint_cost) != 6 or min(self.joint_cost) <= 0:
            raise ValueError(f"ExecutionConfig.joint_cost needs 6 positive costs (base forward, lift, arm, wrist "
                             f"yaw, pitch, roll); got {self.joint_cost}")  # fmt: skip

    @staticmethod
    def from_dict(d: dict | None) -> "ExecutionConfig":
        """From plain data (the eval config's ``execution`` block; `joinjax.settings.from_mapping`)."""
        return from_mapping(ExecutionConfig, d, "execution")


@dataclasses.dataclass
class DriveResult:
    ok: bool
    q: np.ndarray  # configuration at the end (the goal if ok)
    kind: str  # "straight" | "dock" | "via" | ""
    length: float  # m travelled by the base centre
    reason: str = ""


@dataclasses.dataclass
class ExecutionResult:
    """What happened to one grasp. ``stage`` is where it failed ("" on success)."""

    success: bool = False
    stage: str = ""
    reason: str = ""
    completion: float = 0.0
    regrasps: int = 0
    grasped_object: str = ""
    grasped_part: str = ""
    grasp_distance: float = float("nan")
    approach_collision_free: bool = False
    motion_collision_free: bool = False
    standoff: float = float("nan")
    drive_kind: str = ""
    drive_length: float = float("nan")
    task_kind: str = ""
    task_base_travel: float = 0.0  # m the base moved during the task motion
    steps: int = 0

    def as_row(self, prefix: str = "") -> dict:
        return {prefix + k: v for k, v in dataclasses.asdict(self).items()}


# ----------------------------------------------------------------------------- paths
def _interpolate(qa: np.ndarray, qb: np.ndarray, cfg: ExecutionConfig) -> list[np.ndarray]:
    """Joint-space straight line qa -> qb in steps of at most ``joint_step`` / ``angle_step``."""
    d = qb - qa
    lin = max(math.hypot(d[BASE_X], d[BASE_Y]), abs(d[LIFT]), abs(d[ARM]))
    ang = max(abs(d[BASE_YAW]), *np.abs(d[YAW:]))
    n = max(1, int(math.ceil(max(lin / cfg.joint_step, ang / math.radians(cfg.angle_step_deg)))))
    return [qa + d * (k / n) for k in range(1, n + 1)]


def _follow(sim: KinematicSim, qs, forgive=None) -> tuple[bool, int, str]:
    """Step through ``qs``; (ok, steps done, first contact). ``forgive(sim)`` may return pairs to
    ignore at that step (geoms a, geoms b)."""
    for k, q in enumerate(qs):
        sim.set_q(q)
        extra = forgive(sim) if forgive is not None else None
        if extra is not None:
            sim.ignore(*extra)
        contacts = sim.contacts()
        if extra is not None:
            sim.unignore(*extra)
        if contacts:
            return False, k, str(contacts[0])
    return True, len(qs), ""


def _base_path(q0: np.ndarray, waypoints, goal_yaw: float, cfg: ExecutionConfig) -> tuple[list[np.ndarray], float]:
    """Rotate to face each waypoint (driving forward or backward, whichever turns less), translate,
    and finally rotate to ``goal_yaw``: the configurations along it and the distance driven."""
    qs, q, length = [], q0.copy(), 0.0
    astep, lstep = math.radians(cfg.angle_step_deg), 2 * cfg.joint_step

    def rotate_to(yaw):
        nonlocal q
        d = wrap_angle(yaw - q[BASE_YAW])
        n = int(math.ceil(abs(d) / astep))
        for k in range(1, n + 1):
            qk = q.copy()
            qk[BASE_YAW] = q[BASE_YAW] + d * k / n
            qs.append(qk)
        q = q.copy()
        q[BASE_YAW] = q[BASE_YAW] + d

    for x, y in waypoints:
        dx, dy = x - q[BASE_X], y - q[BASE_Y]
        dist = math.hypot(dx, dy)
        if dist < 1e-4:
            continue
        fwd = math.atan2(dy, dx)
        yaw = fwd if abs(wrap_angle(fwd - q[BASE_YAW])) <= math.pi / 2 else wrap_angle(fwd + math.pi)
        rotate_to(yaw)
        n = int(math.ceil(dist / lstep))
        start = q.copy()
        for k in range(1, n + 1):
            qk = start.copy()
            qk[BASE_X], qk[BASE_Y] = start[BASE_X] + dx * k / n, start[BASE_Y] + dy * k / n
            qs.append(qk)
        q = qs[-1].copy()
        length += dist
    rotate_to(goal_yaw)
    return qs, length


def free_space_of(sim: KinematicSim, start_xy, cfg: ExecutionConfig = ExecutionConfig()) -> fs.FreeSpace:
    """The floor's free space of the simulated scene from ``start_xy`` (cached on ``sim``)."""
    key = (np.asarray(start_xy, np.float64).round(6).tobytes(), cfg.free_space)
    cached = getattr(sim, "_free_space", None)
    if cached is not None and cached[0] == key:
        return cached[1]
    from joinjax.base_pose import BODY_GROUPS, footprint_sweep
    from joinjax.robots import load_robot

    body = sim.world.collision_world(include_target=True).select(*BODY_GROUPS)
    free = fs.build_free_space(body, footprint_sweep(load_robot("stretch3")), start_xy, cfg.free_space)
    sim._free_space = (key, free)
    return free


def drive(sim: KinematicSim, q_start: np.ndarray, base_goal, cfg: ExecutionConfig = ExecutionConfig()) -> DriveResult:
    """Drive the stowed complement from ``q_start`` to ``base_goal`` (x, y, theta) (see stage 1)."""
    q_start = np.asarray(q_start, np.float64).copy()
    gx, gy, gth = (float(v) for v in base_goal)
    try:
        waypoints = fs.shortest_path(free_space_of(sim, q_start[:2], cfg), q_start[:2], (gx, gy))
    except fs.NoDrivePath as err:
        return DriveResult(False, q_start, "", float("nan"), f"no drive path: {err}")
    qs, length = _base_path(q_start, [tuple(w) for w in waypoints], gth, cfg)
    ok, _, contact = _follow(sim, qs)
    if not ok:
        sim.set_q(q_start)
        return DriveResult(False, q_start, "", float("nan"), f"the free-space path collides: {contact}")
    q_end = (qs[-1] if qs else q_start).copy()
    q_end[BASE_X], q_end[BASE_Y], q_end[BASE_YAW] = gx, gy, gth
    sim.set_q(q_end)
    return DriveResult(True, q_end, "path", length)


# ----------------------------------------------------------------------------- grasp
def _active_jacobian(sim: KinematicSim) -> np.ndarray:
    J = sim.jacobian()
    th = sim.q[BASE_YAW]
    fwd = math.cos(th) * J[:, BASE_X] + math.sin(th) * J[:, BASE_Y]
    return np.column_stack([fwd, J[:, list(_ACTIVE)]])


def _apply(sim: KinematicSim, q: np.ndarray, dq_a: np.ndarray) -> np.ndarray:
    q = q.copy()
    th = q[BASE_YAW]
    q[BASE_X] += dq_a[0] * math.cos(th)
    q[BASE_Y] += dq_a[0] * math.sin(th)
    q[list(_ACTIVE)] += dq_a[1:]
    return np.clip(q, sim.lower, sim.upper)


def pregrasp(sim: KinematicSim, q_grasp: np.ndarray, approach_world, standoff: float) -> tuple[np.ndarray, float]:
    """(q_pre, standoff used): q* moved ``standoff`` back along the approach by base forward, lift
    and arm (a linear solve on their position Jacobian columns; shortened at the lift / arm limits)."""
    q_grasp = np.asarray(q_grasp, np.float64)
    sim.set_q(q_grasp)
    J = _active_jacobian(sim)[:3, :3]
    a = np.asarray(approach_world, np.float64)
    a = a / np.linalg.norm(a)
    dq = np.linalg.lstsq(J, -a, rcond=None)[0]  # per metre
    s = float(standoff)
    for k, i in ((1, LIFT), (2, ARM)):
        if dq[k] > 1e-12:
            s = min(s, (sim.upper[i] - q_grasp[i]) / dq[k])
        elif dq[k] < -1e-12:
            s = min(s, (sim.lower[i] - q_grasp[i]) / dq[k])
    s = max(s, 0.0)
    q = q_grasp.copy()
    th = q[BASE_YAW]
    q[BASE_X] += s * dq[0] * math.cos(th)
    q[BASE_Y] += s * dq[0] * math.sin(th)
    q[LIFT] += s * dq[1]
    q[ARM] += s * dq[2]
    return q, s


def grasped_part(sim: KinematicSim) -> tuple[str, str, float]:
    """(object, part, distance) of the object part nearest the grasp centre at the current state."""
    world = sim.world
    p = sim.T_world_grasp()[:3, 3]
    best = ("", "", float("inf"))
    for name, obj in world.objects.items():
        for part, ids in obj.geom_ids.items():
            for g in ids:
                d = point_geom_distance(sim.model, sim.data, g, p)
                if d < best[2]:
                    best = (name, part, d)
    return best


def _pose_error(T_ref: np.ndarray, T: np.ndarray) -> np.ndarray:
    """[p_ref - p; log(R_ref R^T)] (`joinjax.evaluation.kinematics.rotation_vector`)."""
    return np.concatenate([T_ref[:3, 3] - T[:3, 3], rotation_vector(T_ref[:3, :3] @ T[:3, :3].T)])


def _track(sim: KinematicSim, seg: Segment, cfg: ExecutionConfig) -> tuple[float, str, str, int]:
    """Track ``seg`` from the current pose: (fraction done, "done" | "limit" | "collision", contact, steps)."""
    T0 = sim.T_world_grasp()
    w_inv = 1.0 / np.asarray(cfg.joint_cost, np.float64)
    n = max(1, int(math.ceil(max(seg.length / cfg.task_step, seg.rotation / math.radians(cfg.task_angle_step_deg)))))
    rot_tol = math.radians(cfg.track_rot_tol_deg)
    for k in range(1, n + 1):
        T_ref = seg.pose(k / n, T0)
        q_prev = sim.q.copy()
        q = q_prev
        for _ in range(3):
            e = _pose_error(T_ref, sim.T_world_grasp())
            J = _active_jacobian(sim)
            dq = w_inv * (J.T @ np.linalg.solve((J * w_inv) @ J.T + cfg.damping * np.eye(6), e))
            q = _apply(sim, q, dq)
            sim.set_q(q)
        e = _pose_error(T_ref, sim.T_world_grasp())
        sim.base_travel = getattr(sim, "base_travel", 0.0) + math.hypot(q[BASE_X] - q_prev[BASE_X], q[BASE_Y] - q_prev[BASE_Y])
        if np.linalg.norm(e[:3]) > cfg.track_pos_tol or np.linalg.norm(e[3:]) > rot_tol:
            sim.set_q(q_prev)
            return (k - 1) / n, "limit", "", k - 1
        contacts = sim.contacts()
        if contacts:
            sim.set_q(q_prev)
            return (k - 1) / n, "collision", str(contacts[0]), k - 1
    return 1.0, "done", "", n


def _run_task(sim: KinematicSim, task: TaskSpec, out: ExecutionResult, cfg: ExecutionConfig) -> None:
    """Execute the task program (regrasping rotations), filling ``out``."""
    out.motion_collision_free = True
    for seg in task.segments:
        if not (seg.main and task.regrasp):
            frac, status, contact, steps = _track(sim, seg, cfg)
            out.steps += steps
            if seg.main:
                out.completion = frac
            if status != "done":
                out.stage = "motion"
                out.motion_collision_free = status != "collision"
                what = "main motion" if seg.main else f"preparatory {seg.kind}"
                out.reason = f"{what} stopped at {frac:.0%}: " + (f"collision {contact}" if contact else "a joint ran out (limit / singularity)")
                return
            continue
        # a rotation with regrasps
        total, done = seg.angle, 0.0
        min_gain = math.radians(cfg.min_regrasp_gain_deg)
        carried = list(task.carried_geoms)
        while True:
            frac, status, contact, steps = _track(sim, seg.scaled((total - done) / total), cfg)
            out.steps += steps
            gain = frac * (total - done)
            done += gain
            out.completion = done / total
            if status == "done":
                break
            if status == "collision":
                out.stage, out.motion_collision_free = "motion", False
                out.reason = f"rotation stopped at {out.completion:.0%}: collision {contact}"
                return
            if out.regrasps > 0 and gain < min_gain:
                out.stage = "motion"
                out.reason = f"stuck at {out.completion:.0%} after {out.regrasps} regrasps (gained {math.degrees(gain):.1f} deg)"
                return
            if out.regrasps >= cfg.max_regrasps:
                out.stage = "motion"
                out.reason = f"{cfg.max_regrasps} regrasps and still at {out.completion:.0%}"
                return
            # regrasp: open, turn back about the axis (nothing carried), close
            sim.detach()
            sim.set_gripper(True)
            back = dataclasses.replace(seg, angle=-math.copysign(2 * math.pi, seg.angle))
            bfrac, bstatus, bcontact, bsteps = _track(sim, back, cfg)
            out.steps += bsteps
            if bstatus == "collision":
                out.stage, out.motion_collision_free = "motion", False
                out.reason = f"regrasp {out.regrasps + 1}: collision turning back {bcontact}"
                return
            if bfrac * 2 * math.pi < min_gain:
                out.stage = "motion"
                out.reason = f"regrasp {out.regrasps + 1}: the wrist cannot turn back ({math.degrees(bfrac * 2 * math.pi):.1f} deg)"
                return
            sim.set_gripper(False)
            sim.attach(carried)
            out.regrasps += 1


def execute(world, base_pose_world, q_view, q_grasp, approach_world, cfg: ExecutionConfig = ExecutionConfig(),
            sim: KinematicSim | None = None) -> ExecutionResult:  # fmt: skip
    """Execute one grasp from the world's summon configuration (stages 1-5 of the module
    docstring). ``sim`` (reset here) may be reused across calls on the same world; the head
    keeps ``q_view``'s pan / tilt throughout. Never raises for a failed execution."""
    sim = sim or KinematicSim(world, penetration_tol=cfg.penetration_tol)
    sim.reset()
    out = ExecutionResult(task_kind=task_kind(world))
    truth = world.truth
    target = world.objects[truth.target_object]
    target_geoms = np.array(target.all_geom_ids, int)
    part_geoms = np.array(target.geom_ids[truth.target_part], int)
    q_summon = np.asarray(world.q_complement, np.float64).copy()
    q_summon[[8, 9]] = np.asarray(q_view, np.float64)[[8, 9]]
    q_grasp = np.asarray(q_grasp, np.float64).copy()
    q_grasp[[8, 9]] = q_summon[[8, 9]]
    if not (np.all(q_grasp >= sim.lower - 1e-6) and np.all(q_grasp <= sim.upper + 1e-6)):
        out.stage, out.reason = "reach", "q* is outside the joint limits"
        return out
    base_goal = np.asarray(base_pose_world, np.float64)
    z_table = float(world.T_world_table[2, 3])

    sim.set_q(q_grasp)
    p_goal = sim.T_world_grasp()[:3, 3].copy()
    fingers = sim.gripper_geoms[1:]
    # the fingers close on the target part: their contact with it is the grasp, never a
    # collision; the palm may touch it in the last near_target only
    sim.ignore(fingers, part_geoms)

    def forgive(s):
        if np.linalg.norm(s.T_world_grasp()[:3, 3] - p_goal) < cfg.near_target:
            return sim.gripper_geoms[:1], part_geoms
        return None

    failure = None
    for standoff in cfg.standoffs:
        q_pre, out.standoff = pregrasp(sim, q_grasp, approach_world, standoff)
        sim.set_q(q_pre)
        z_pre = sim.T_world_grasp()[2, 3]
        lift_safe = float(np.clip(q_pre[LIFT] + max(0.0, z_table + cfg.travel_clearance - z_pre), sim.lower[LIFT], sim.upper[LIFT]))
        # 1. lift to the travel height at the summon pose, drive there (arm retracted)
        q0 = q_summon.copy()
        q0[LIFT] = max(lift_safe, q_summon[LIFT])
        sim.set_q(q_summon)
        ok, steps, contact = _follow(sim, _interpolate(q_summon, q0, cfg))
        out.steps += steps
        if not ok:
            failure = failure or ("drive", f"raising the lift at the summon pose: collision {contact}")
            continue
        d = drive(sim, q0, base_goal, cfg)
        out.drive_kind, out.drive_length = d.kind, d.length
        if not d.ok:
            failure = failure or ("drive", d.reason)
            break  # the same drive for every standoff
        # 2. reach: wrist, arm + base forward at the travel height, then the lift to q_pre's
        q1 = d.q.copy()
        q1[[YAW, PITCH, ROLL]] = q_grasp[[YAW, PITCH, ROLL]]
        q2 = q_pre.copy()
        q2[LIFT] = q1[LIFT]
        path = _interpolate(d.q, q1, cfg) + _interpolate(q1, q2, cfg) + _interpolate(q2, q_pre, cfg)
        ok, steps, contact = _follow(sim, path)
        out.steps += steps
        if not ok:
            failure = failure or ("reach", f"collision {contact}")
            continue
        # 3. approach
        ok, steps, contact = _follow(sim, _interpolate(q_pre, q_grasp, cfg), forgive)
        out.steps += steps
        if not ok:
            failure = failure or ("approach", f"collision {contact}")
            continue
        failure = None
        break
    if failure is not None:
        out.stage, out.reason = failure
        return out
    out.approach_collision_free = True

    # 4. grasp
    obj, part, dist = grasped_part(sim)
    out.grasped_object, out.grasped_part, out.grasp_distance = obj, part, dist
    if dist > cfg.contact_tol:
        out.stage, out.reason = "grasp", f"nothing between the fingers (nearest: {obj}/{part}, {dist * 100:.1f} cm)"
        return out
    if (obj, part) != (truth.target_object, truth.target_part):
        kind = "object" if obj != truth.target_object else "part"
        out.stage, out.reason = "grasp", f"wrong {kind}: grasped {obj}/{part}, the task needs {truth.target_object}/{truth.target_part}"
        return out
    sim.set_gripper(False)
    task = build_task(world, sim)
    sim.attach(task.carried_geoms)
    sim.ignore(sim.gripper_geoms, target_geoms)
    carried = set(task.carried_geoms)
    sim.ignore(task.carried_geoms, [g for g in target_geoms if g not in carried])
    if task.anchor_follows:
        sim.ignore(task.carried_geoms, sim.anchor_geoms)

    # 5. task motion
    sim.base_travel = 0.0
    _run_task(sim, task, out, cfg)
    out.task_base_travel = float(sim.base_travel)
    if out.stage == "":
        out.success, out.completion = True, 1.0
    elif out.stage == "motion" and out.motion_collision_free and out.completion >= task.success_fraction - 1e-9:
        # the scene's success rule: this much of the main motion, without a collision
        out.success, out.stage = True, ""
    return out
