"""Kinematic execution of a proposed grasp in the scene's MuJoCo model, with collision checks.

The stages (in the order of `joinjax.hardware.execute.plan_commands` on the robot; every step of
every stage is checked against the scene, `joinjax.evaluation.sim`):

1. drive (`drive`): at the summon pose the lift (`RobotSpec.lift_joint`; none for TIAGo: it
   drives with its arm tucked) rises to the travel height (the pre-grasp height, or higher so
   the grasp centre is ``travel_clearance`` (0.25 m) above the table top),
   then the base drives to the Phase-2 pose along the shortest path through the floor's
   rotation-safe free space (`joinjax.free_space`, built from the scene's body obstacles
   once per simulator with the complement's own footprint geoms, the same map as Phase 2's
   ``drive`` filter): turn to face each
   waypoint, translate, and at the goal turn in place to its heading; every 2 cm and 2
   degrees is checked against the whole scene (the target included). A goal outside the
   start's free component, or a path that collides (the raised arm meeting something the map
   leaves out), fails the drive.
2. reach: the arm's revolute joints turn to q*'s (the prismatic ones where they are: the
   Stretch's wrist turns with its arm retracted), then the arm and the base, translating along
   its heading, move to the pre-grasp configuration q_pre (still at the travel height), then
   the lift moves to q_pre's. q_pre is ``standoff`` back from the grasp along the approach
   axis with the grasp frame's orientation held (`pregrasp`); the gripper is open (a parallel
   gripper's finger boxes at the Phase-3 opening). When this or the approach collides, the
   next of ``standoffs`` (0.10, 0.05, 0.02 m) is tried. Without a lift (TIAGo) the arm unfolds
   at the goal, after the drive (the unfolded arm leaves the footprint the drive map sweeps):
   stowed -> the spec's ``reach_via`` configurations -> q_pre raised to the travel height ->
   q_pre, through the first 0, 1, 2, ... of the vias whose whole path is collision-free
   (TIAGo: PAL's ``unfold_arm``; the direct joint-space move sweeps the forearm through the
   table top).
3. approach: q_pre -> q* (a straight line along the approach for the Stretch, whose pre-grasp
   moves prismatic joints only). The fingers may touch the target PART (they close on it: a
   kinematic model cannot let the part centre itself between them), the palm only within the
   last ``near_target`` (2 cm); anything else is a collision.
4. grasp: the grasped (object, part) is the part nearest the tool frame at q* (MuJoCo's FK),
   if within ``contact_tol`` (2 cm); it must be the scene's target part. The gripper closes
   (a fixed hand, TIAGo's Hey5, keeps its shape: the same rule judges its grasp); the carried
   geoms (`joinjax.evaluation.tasks`) follow the grasp frame.
5. task motion: resolved-rate tracking of the task program (`joinjax.evaluation.tasks`), step
   by step (5 mm / 1.5 degrees), weighted as the Stretch's own IK weighs its joints:
   q <- q + W^-1 J^T (J W^-1 J^T + damping I)^-1 e (three iterations a step), J the grasp
   frame's Jacobian over the complement's task joints (`task_joints`: the base's forward
   motion along its heading, then the spec's arm joints; Stretch: base forward, lift, arm,
   wrist yaw, pitch, roll; TIAGo: base forward, torso, arm 1-7), W = diag(``joint_cost``)
   (default the spec's `RobotSpec.task_joint_cost`; Stretch: the base's translation 10, lift
   and arm 1, wrist 0.5), clipped to the joint limits; the base's travel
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
from joinjax.scene.oracle import point_geom_distance
from joinjax.evaluation.sim import KinematicSim
from joinjax.evaluation.task_joints import active_jacobian, apply_rate, offset_pose, pose_error, pregrasp, task_joints
from joinjax.settings import from_mapping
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
    "task_joints",
]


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
    #: cost of each of the complement's `task_joints` in the task's resolved rate (Stretch: base
    #: forward, lift, arm, wrist yaw, pitch, roll); None: its spec's ``task_joint_cost``
    joint_cost: tuple[float, ...] | None = None
    free_space: fs.FreeSpaceConfig = dataclasses.field(default_factory=fs.FreeSpaceConfig)

    def __post_init__(self):
        if self.joint_cost is not None and (len(self.joint_cost) == 0 or min(self.joint_cost) <= 0):
            raise ValueError(f"ExecutionConfig.joint_cost needs one positive cost per task joint of the complement "
                             f"(Stretch: base forward, lift, arm, wrist yaw, pitch, roll); got {self.joint_cost}")  # fmt: skip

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
def _interpolate(sim: KinematicSim, qa: np.ndarray, qb: np.ndarray, cfg: ExecutionConfig) -> list[np.ndarray]:
    """Joint-space straight line qa -> qb in steps of at most ``joint_step`` (base translation,
    prismatic joints) / ``angle_step`` (base heading, revolute joints)."""
    d = qb - qa
    moving = np.ones(len(d), bool)
    moving[[sim.base_x, sim.base_y, sim.base_yaw]] = False
    lin = max(math.hypot(d[sim.base_x], d[sim.base_y]), *np.abs(d[moving & sim.prismatic]))
    ang = max(abs(d[sim.base_yaw]), *np.abs(d[moving & ~sim.prismatic]))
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


def _via_sequences(sim: KinematicSim, q: np.ndarray, via) -> list[list[np.ndarray]]:
    """The candidate via sequences of the reach from ``q`` (`RobotSpec.reach_via`): none, the first
    one, the first two, ...; each via is ``q`` with its joints set (clipped to the limits)."""
    qs = []
    for v in via:
        qv = q.copy()
        for name, value in v.items():
            i = sim.index(name)
            qv[i] = float(np.clip(value, sim.lower[i], sim.upper[i]))
        qs.append(qv)
    return [qs[:k] for k in range(len(qs) + 1)]


def _unfold(sim: KinematicSim, q_start: np.ndarray, q_high: np.ndarray, q_pre: np.ndarray, via, cfg: ExecutionConfig) -> tuple[bool, int, str, int]:
    """The reach of an arm without a lift joint, at the goal: q_start (stowed) -> via_1 .. via_k
    -> q_high -> q_pre, each leg a checked joint-space line, k the first of 0, 1, .., len(via)
    whose whole path is collision-free; (ok, steps checked over all tries, the direct move's
    first contact and, where every try collides, the last one's; k, -1 where none is free)."""
    steps, contacts = 0, []
    for seq in _via_sequences(sim, q_start, via):
        knots = [q_start, *seq, q_high, q_pre]
        path = [q for a, b in zip(knots[:-1], knots[1:]) for q in _interpolate(sim, a, b, cfg)]
        sim.set_q(q_start)
        ok, n, contact = _follow(sim, path)
        steps += n
        if ok:
            return True, steps, "", len(seq)
        contacts.append(f"{contact} (via {len(seq)})")
    return False, steps, contacts[0] if len(contacts) == 1 else f"{contacts[0]}; {contacts[-1]}", -1


def _base_path(sim: KinematicSim, q0: np.ndarray, waypoints, goal_yaw: float, cfg: ExecutionConfig) -> tuple[list[np.ndarray], float]:
    """Rotate to face each waypoint (driving forward or backward, whichever turns less), translate,
    and finally rotate to ``goal_yaw``: the configurations along it and the distance driven."""
    BASE_X, BASE_Y, BASE_YAW = sim.base_x, sim.base_y, sim.base_yaw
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
    """The floor's free space of the simulated scene from ``start_xy`` for the complement's own
    footprint (`RobotSpec.collision_geoms` ``"footprint"``, swept turning in place; cached on ``sim``)."""
    key = (np.asarray(start_xy, np.float64).round(6).tobytes(), cfg.free_space)
    cached = getattr(sim, "_free_space", None)
    if cached is not None and cached[0] == key:
        return cached[1]
    from joinjax.base_pose import BODY_GROUPS, footprint_sweep

    body = sim.world.collision_world(include_target=True).select(*BODY_GROUPS)
    free = fs.build_free_space(body, footprint_sweep(sim.world.complement), start_xy, cfg.free_space)
    sim._free_space = (key, free)
    return free


def drive(sim: KinematicSim, q_start: np.ndarray, base_goal, cfg: ExecutionConfig = ExecutionConfig()) -> DriveResult:
    """Drive the stowed complement from ``q_start`` to ``base_goal`` (x, y, theta) (see stage 1)."""
    q_start = np.asarray(q_start, np.float64).copy()
    gx, gy, gth = (float(v) for v in base_goal)
    xy = q_start[[sim.base_x, sim.base_y]]
    try:
        waypoints = fs.shortest_path(free_space_of(sim, xy, cfg), xy, (gx, gy))
    except fs.NoDrivePath as err:
        return DriveResult(False, q_start, "", float("nan"), f"no drive path: {err}")
    qs, length = _base_path(sim, q_start, [tuple(w) for w in waypoints], gth, cfg)
    ok, _, contact = _follow(sim, qs)
    if not ok:
        sim.set_q(q_start)
        return DriveResult(False, q_start, "", float("nan"), f"the free-space path collides: {contact}")
    q_end = (qs[-1] if qs else q_start).copy()
    q_end[sim.base_x], q_end[sim.base_y], q_end[sim.base_yaw] = gx, gy, gth
    sim.set_q(q_end)
    return DriveResult(True, q_end, "path", length)


# ----------------------------------------------------------------------------- grasp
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


def _track(sim: KinematicSim, seg: Segment, cfg: ExecutionConfig) -> tuple[float, str, str, int]:
    """Track ``seg`` from the current pose: (fraction done, "done" | "limit" | "collision", contact, steps)."""
    T0 = sim.T_world_grasp()
    active, cost = task_joints(sim, cfg.joint_cost)
    w_inv = 1.0 / cost
    # the grasp centre moves at most task_step a step (a rotation's arc about a distant pivot too)
    # and turns at most task_angle_step_deg
    path = seg.path_length(T0[:3, 3])
    n = max(1, int(math.ceil(max(path / cfg.task_step, seg.rotation / math.radians(cfg.task_angle_step_deg)))))
    rot_tol = math.radians(cfg.track_rot_tol_deg)
    damping = cfg.damping * np.eye(6)
    for k in range(1, n + 1):
        T_ref = seg.pose(k / n, T0)
        q_prev = sim.q.copy()
        q = q_prev
        for _ in range(3):
            e = pose_error(T_ref, sim.T_world_grasp())
            J = active_jacobian(sim, active)
            dq = w_inv * (J.T @ np.linalg.solve((J * w_inv) @ J.T + damping, e))
            q = apply_rate(sim, q, dq, active)
            sim.set_q(q)
        e = pose_error(T_ref, sim.T_world_grasp())
        bx, by = sim.base_x, sim.base_y
        sim.base_travel = getattr(sim, "base_travel", 0.0) + math.hypot(q[bx] - q_prev[bx], q[by] - q_prev[by])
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
    head = list(sim.head_idx)
    q_summon = np.asarray(world.q_complement, np.float64).copy()
    q_summon[head] = np.asarray(q_view, np.float64)[head]
    q_grasp = np.asarray(q_grasp, np.float64).copy()
    q_grasp[head] = q_summon[head]
    if not (np.all(q_grasp >= sim.lower - 1e-6) and np.all(q_grasp <= sim.upper + 1e-6)):
        out.stage, out.reason = "reach", "q* is outside the joint limits"
        return out
    base_goal = np.asarray(base_pose_world, np.float64)
    z_table = float(world.T_world_table[2, 3])

    sim.set_q(q_grasp)
    p_goal = sim.T_world_grasp()[:3, 3].copy()
    fingers = sim.finger_geoms
    # the fingers close on the target part: their contact with it is the grasp, never a
    # collision; the palm may touch it in the last near_target only
    sim.ignore(fingers, part_geoms)

    def forgive(s):
        if np.linalg.norm(s.T_world_grasp()[:3, 3] - p_goal) < cfg.near_target:
            return sim.palm_geoms, part_geoms
        return None

    lift_joint = world.complement.spec.lift_joint
    i_lift = None if lift_joint is None else sim.index(lift_joint)
    # the arm's revolute joints (the Stretch's wrist): turned to q*'s before the arm extends
    turn = [i for i in sim.arm_idx if not sim.prismatic[i]]
    failure = None
    for standoff in cfg.standoffs:
        q_pre, out.standoff = pregrasp(sim, q_grasp, approach_world, standoff, joint_cost=cfg.joint_cost, damping=cfg.damping)
        sim.set_q(q_pre)
        z_pre = sim.T_world_grasp()[2, 3]
        # 1. lift to the travel height at the summon pose, drive there (arm retracted)
        q0 = q_summon.copy()
        raise_by = max(0.0, z_table + cfg.travel_clearance - z_pre)
        if i_lift is not None:
            lift_safe = float(np.clip(q_pre[i_lift] + raise_by, sim.lower[i_lift], sim.upper[i_lift]))
            q0[i_lift] = max(lift_safe, q_summon[i_lift])
        else:  # no lift (TIAGo): q_pre raised to the travel height by the arm, orientation held
            q_high = offset_pose(sim, q_pre, (0.0, 0.0, raise_by), joint_cost=cfg.joint_cost, damping=cfg.damping)
        sim.set_q(q_summon)
        ok, steps, contact = _follow(sim, _interpolate(sim, q_summon, q0, cfg))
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
        # (without a lift: the arm to q_pre raised to the travel height, then down onto q_pre)
        if i_lift is not None:
            q1 = d.q.copy()
            q1[turn] = q_grasp[turn]
            q2 = q_pre.copy()
            q2[i_lift] = q1[i_lift]
            path = _interpolate(sim, d.q, q1, cfg) + _interpolate(sim, q1, q2, cfg) + _interpolate(sim, q2, q_pre, cfg)
            ok, steps, contact = _follow(sim, path)
            out.steps += steps
        else:
            ok, steps, contact, _ = _unfold(sim, d.q, q_high, q_pre, world.complement.spec.reach_via, cfg)
            out.steps += steps
        if not ok:
            failure = failure or ("reach", f"collision {contact}")
            continue
        # 3. approach
        ok, steps, contact = _follow(sim, _interpolate(sim, q_pre, q_grasp, cfg), forgive)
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
