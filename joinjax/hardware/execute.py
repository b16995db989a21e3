"""From a `Plan` to an ordered list of robot commands, and their (dry-run by default) execution.

`plan_commands` turns a plan into `Command` records, checked against `SafetyLimits` as they are
made, so that a plan with one bad command is refused before anything moves. `execute_plan`
prints them and, only with ``dry_run=False``, sends them to a `ComplementRobot` inside
`stop_on_error`. The sequence (paper Section 4: drive, then grasp, then hand over):

    prepare   open_gripper; point_head (the Phase-2 view's pan / tilt, aimed at the target)
    drive     move_base: along ``waypoints`` when given (rotate to face each, translate), then
              rotate to face the pre-grasp base pose, translate, rotate to its heading
    reach     move_arm lift; move_arm arm; move_arm wrist yaw / pitch / roll   (pre-grasp)
    approach  ``approach_steps`` waypoints along the approach direction: move_base (when the
              approach has a component along the base's heading) and move_arm lift / arm
    grasp     close_gripper
    handback  hand_back: the operator teleoperates from here

Pre-grasp standoff. The Stretch's lift, telescoping arm and base translation along its heading
are three prismatic motions (along world z, the base's -y and the base's +x), so moving the grasp
frame by ``-s a`` (``a`` = ``plan.approach_world``, ``s`` = the standoff) without turning it is
the linear solve ``A dq = -s a`` with ``A = [dp/d forward, dp/d lift, dp/d arm]`` taken from the
model's Jacobian at q* (exact for prismatic joints; checked by FK). The standoff shrinks when
the lift or arm would leave its limits, and the commands say so. Between approach waypoints the
joints move one after another (the base, then lift and arm together), so the path leaves the
straight line by at most one step, ``s / approach_steps``.

The drive goes to the base pose of the PRE-GRASP configuration, i.e. ``plan.q_grasp[:3]`` (the
Phase-2 pose plus any virtual base motion of Phase 3) moved back along its heading by the
approach's forward part.

On a robot Phase 3 needs the close-range view taken AT the Phase-2 pose, so the paper's flow is
two-step: `execute_drive` (aim the head, drive to ``DriveResult.base_pose_world``), look, plan
the grasp, then `execute_plan` (whose drive stage is then only the small Phase-3 correction).
Commands are always computed from the robot's current ``joint_state()``.

Waypoints. `drive_waypoints` turns the Phase-2 drive into the intermediate positions of the
shortest path through ``DriveResult.free_space`` (the floor's rotation-safe free space, the map
of Phase 2's ``drive`` filter, `joinjax.free_space.shortest_path`), so the robot drives the path
the planner checked, as the simulated executor does, not a straight line through a table leg.
With the filter off (an unrestricted map) there are none and the drive is straight.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from joinjax.hardware.base import (
    STRETCH_JOINTS,
    SafetyLimits,
    base_segments,
    stop_on_error,
    wrap_angle,
)
from joinjax.hardware.errors import PlanExecutionError, RobotStateError

__all__ = [
    "STAGES",
    "Command",
    "ExecutionConfig",
    "pregrasp_configuration",
    "plan_commands",
    "drive_commands",
    "drive_waypoints",
    "execute_plan",
    "execute_drive",
    "run_command",
    "run_commands",
    "check_reading",
    "READING_SLACK",
]

#: how far (m or rad) a joint reading may sit outside its position limits before it is refused
#: as implausible (encoders settle a little past a limit; a NaN or a metre past it is a fault)
READING_SLACK = 0.05

GRASP_FRAME = "link_grasp_center"
STAGES = ("prepare", "drive", "reach", "approach", "grasp", "handback")
_I = {name: i for i, name in enumerate(STRETCH_JOINTS)}


@dataclass(frozen=True)
class Command:
    """One robot command: ``name`` (a `ComplementRobot` method: ``open_gripper``, ``point_head``,
    ``move_base``, ``move_arm``, ``close_gripper``, ``hand_back``), its targets ``args`` with their
    ``units``, the commanded ``speeds`` (m/s, rad/s), a ``timeout`` (s), the ``stage`` it belongs
    to and a human ``note``."""

    name: str
    args: Mapping[str, float] = field(default_factory=dict)
    units: Mapping[str, str] = field(default_factory=dict)
    speeds: Mapping[str, float] = field(default_factory=dict)
    timeout: float = 0.0
    stage: str = ""
    note: str = ""
    speed_units: Mapping[str, str] = field(default_factory=dict)

    def describe(self) -> str:
        """One line: ``move_arm  joint_lift=0.8120 m @0.0550 m/s  (timeout 12.3 s)  set the lift``."""
        parts = [f"{self.name:<13}"]
        for key, value in self.args.items():
            unit = self.units.get(key, "")
            text = f"{key}={value:+.4f}{(' ' + unit) if unit else ''}"
            if unit == "rad":
                text += f" ({math.degrees(value):+.1f} deg)"
            parts.append(text)
        if self.speeds:
            parts.append("@ " + ", ".join(f"{k} {v:.3f} {self.speed_units.get(k, '')}".rstrip() for k, v in self.speeds.items()))
        if self.timeout:
            parts.append(f"(timeout {self.timeout:.1f} s)")
        if self.note:
            parts.append("- " + self.note)
        return "  ".join(parts)

    def __str__(self) -> str:
        return self.describe()


@dataclass(frozen=True)
class ExecutionConfig:
    """How a plan is executed.

    standoff: pre-grasp distance (m) back along the approach direction; approach_steps:
    waypoints of the approach; speed_fraction / approach_speed_fraction: commanded speed as a
    fraction of each joint's safety cap (drive and reach / approach); timeout_factor and
    timeout_margin: a motion's timeout is ``factor * nominal duration + margin`` (s), the nominal
    duration being distance / commanded speed; gripper_timeout (s); position_tol (m) and
    heading_tol (rad): base motions smaller than these are left out; point_head: aim the head
    as in the plan's Phase-2 view before driving.
    """

    standoff: float = 0.10
    approach_steps: int = 4
    speed_fraction: float = 0.5
    approach_speed_fraction: float = 0.25
    timeout_factor: float = 2.0
    timeout_margin: float = 5.0
    gripper_timeout: float = 5.0
    position_tol: float = 0.003
    heading_tol: float = 0.002
    point_head: bool = True

    def __post_init__(self):
        if not self.standoff >= 0:
            raise ValueError(f"ExecutionConfig.standoff must be >= 0 m, got {self.standoff}")
        if self.approach_steps < 1:
            raise ValueError(f"ExecutionConfig.approach_steps must be >= 1, got {self.approach_steps}")
        for name in ("speed_fraction", "approach_speed_fraction"):
            value = getattr(self, name)
            if not 0 < value <= 1:
                raise ValueError(f"ExecutionConfig.{name} must be in (0, 1] (a fraction of the caps), got {value}")


# --------------------------------------------------------------------------- readings
def check_reading(q, safety: SafetyLimits, *, slack: float = READING_SLACK) -> np.ndarray:
    """A joint reading (`STRETCH_JOINTS` order) if physically plausible, else `RobotStateError`.

    Plausible: 10 real numbers, every one finite, each joint within its position limits
    widened by ``slack`` (m or rad), and the base (x, y) inside ``safety.workspace`` widened
    by ``slack``. Commands computed from an implausible reading would be nonsense (a NaN lift
    turns every timeout and waypoint into NaN), so execution stops before the next command.
    """
    try:
        q = np.asarray(q, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError, OverflowError):
        raise RobotStateError(f"joint reading {q!r:.120} is not numbers; nothing more is sent") from None
    if q.shape != (len(STRETCH_JOINTS),):
        raise RobotStateError(f"joint reading has {q.size} values, expected the {len(STRETCH_JOINTS)} Stretch joints")
    bad = [name for name, v in zip(STRETCH_JOINTS, q) if not math.isfinite(v)]
    if bad:
        raise RobotStateError(f"joint reading of {', '.join(bad)} is not finite ({q.tolist()}); nothing more is sent "
                              "(check the sensor / driver, then home the robot)")  # fmt: skip
    for name, v in zip(STRETCH_JOINTS, q):
        if name not in safety.joint_names:
            continue
        i = safety.index(name)
        lo, hi = float(safety.lower[i]), float(safety.upper[i])
        if not lo - slack <= v <= hi + slack:
            raise RobotStateError(f"joint reading {name} = {v:.4f} {safety.units[i]} is outside its range [{lo:.4f}, "
                                  f"{hi:.4f}] (+-{slack}); nothing more is sent")  # fmt: skip
    x0, y0, x1, y1 = safety.workspace
    if not (x0 - slack <= q[0] <= x1 + slack and y0 - slack <= q[1] <= y1 + slack):
        raise RobotStateError(f"base reading ({q[0]:.3f}, {q[1]:.3f}) m is outside the workspace x in [{x0}, {x1}], "
                              f"y in [{y0}, {y1}] m; nothing more is sent")  # fmt: skip
    return q


# --------------------------------------------------------------------------- plan checks
def _check_plan(plan) -> tuple[np.ndarray, np.ndarray]:
    names = tuple(plan.joint_names or ())
    if names and names != STRETCH_JOINTS:
        raise PlanExecutionError(
            f"plan.joint_names {names} are not the Stretch 3 joints in joinjax order {STRETCH_JOINTS}; "
            "the robot adapters execute Stretch 3 plans only"
        )
    q_grasp = np.asarray(plan.q_grasp, dtype=np.float64).reshape(-1)
    q_view = np.asarray(plan.q_view, dtype=np.float64).reshape(-1)
    for name, q in (("q_grasp", q_grasp), ("q_view", q_view)):
        if q.shape != (len(STRETCH_JOINTS),) or not np.all(np.isfinite(q)):
            raise PlanExecutionError(f"plan.{name} must be {len(STRETCH_JOINTS)} finite joint values, got {q}")
    return q_grasp, q_view


def _approach_direction(plan) -> np.ndarray:
    a = None if plan.approach_world is None else np.asarray(plan.approach_world, dtype=np.float64).reshape(-1)
    if a is None or a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-9:
        # the grasp frame's x axis is the approach axis (palm -> fingertips; joinjax.geometry)
        a = np.asarray(plan.T_world_grasp, dtype=np.float64)[:3, 0]
    return a / np.linalg.norm(a)


def pregrasp_configuration(plan, robot=None, standoff: float = 0.10, *, consistency_tol: float = 0.02):
    """``(q_pre, standoff_used, dq_per_m)``: the configuration ``standoff`` m back along the approach.

    ``dq_per_m`` = (base forward, lift, arm) per metre of standoff, solving ``A dq = -a``
    (``A`` = the grasp frame's position Jacobian over base-forward, lift and arm at q*). The
    standoff is the largest s <= ``standoff`` keeping lift and arm within limits. Raises
    `PlanExecutionError` when FK(q*) is more than ``consistency_tol`` m from ``plan.T_world_grasp``.
    """
    if robot is None:
        from joinjax.robots import load_robot

        robot = load_robot("stretch3")
    q_grasp, _ = _check_plan(plan)
    p, _, J = robot.fk_jacobian(q_grasp, GRASP_FRAME)
    p, J = np.asarray(p, dtype=np.float64), np.asarray(J, dtype=np.float64)
    p_plan = np.asarray(plan.T_world_grasp, dtype=np.float64)[:3, 3]
    if np.linalg.norm(p - p_plan) > consistency_tol:
        raise PlanExecutionError(
            f"plan inconsistent: FK of q_grasp puts {GRASP_FRAME} at {np.round(p, 4)} but T_world_grasp is at "
            f"{np.round(p_plan, 4)} ({np.linalg.norm(p - p_plan) * 100:.1f} cm apart, tolerance {consistency_tol * 100:.1f} cm)"
        )
    th = q_grasp[_I["base_yaw"]]
    forward = math.cos(th) * J[:3, _I["base_x"]] + math.sin(th) * J[:3, _I["base_y"]]
    A = np.stack([forward, J[:3, _I["joint_lift"]], J[:3, _I["joint_arm"]]], axis=1)
    if np.linalg.cond(A) > 1e6:
        raise PlanExecutionError(f"base-forward / lift / arm do not span 3-D at q_grasp (cond {np.linalg.cond(A):.1e})")
    dq = np.linalg.solve(A, -_approach_direction(plan))  # per metre of standoff
    s = float(standoff)
    lo, hi = np.asarray(robot.lower, dtype=np.float64), np.asarray(robot.upper, dtype=np.float64)
    for k, name in ((1, "joint_lift"), (2, "joint_arm")):
        i = _I[name]
        if dq[k] > 1e-12:
            s = min(s, (hi[i] - q_grasp[i]) / dq[k])
        elif dq[k] < -1e-12:
            s = min(s, (lo[i] - q_grasp[i]) / dq[k])
    s = max(s, 0.0)
    return _offset(q_grasp, dq, s), s, dq


def _offset(q: np.ndarray, dq: np.ndarray, s: float) -> np.ndarray:
    out = q.copy()
    th = q[_I["base_yaw"]]
    out[_I["base_x"]] += s * dq[0] * math.cos(th)
    out[_I["base_y"]] += s * dq[0] * math.sin(th)
    out[_I["joint_lift"]] += s * dq[1]
    out[_I["joint_arm"]] += s * dq[2]
    return out


# --------------------------------------------------------------------------- command building
class _Builder:
    def __init__(self, q_start: np.ndarray, safety: SafetyLimits, cfg: ExecutionConfig):
        self.q = np.asarray(q_start, dtype=np.float64).copy()
        self.safety = safety
        self.cfg = cfg
        self.commands: list[Command] = []

    def _timeout(self, nominal: float, motion: str) -> float:
        timeout = self.cfg.timeout_factor * nominal + self.cfg.timeout_margin
        return self.safety.check_timeout(timeout, motion=motion)

    def gripper(self, name: str, stage: str, note: str):
        timeout = self.safety.check_timeout(self.cfg.gripper_timeout, motion=name)
        self.commands.append(Command(name, timeout=timeout, stage=stage, note=note))

    def joints(self, name: str, targets: Mapping[str, float], fraction: float, stage: str, note: str):
        targets = self.safety.check_joints(targets)
        speeds, nominal = {}, 0.0
        for joint, value in targets.items():
            speeds[joint] = self.safety.check_velocity(joint, fraction * self.safety.cap(joint))
            nominal = max(nominal, abs(value - self.q[_I[joint]]) / speeds[joint])
        timeout = self._timeout(nominal, f"{name} {', '.join(targets)}")
        units = {joint: self.safety.unit(joint) for joint in targets}
        if name == "point_head":
            args = {"pan": targets["joint_head_pan"], "tilt": targets["joint_head_tilt"]}
            units = {"pan": "rad", "tilt": "rad"}
        else:
            args = dict(targets)
        speed_units = {joint: self.safety.unit(joint) + "/s" for joint in targets}
        self.commands.append(Command(name, args, units, speeds, timeout, stage, note, speed_units))
        for joint, value in targets.items():
            self.q[_I[joint]] = value

    def base(self, goal: Sequence[float], fraction: float, stage: str, note: str, position_tol: float | None = None,
             waypoints: Sequence[Sequence[float]] = ()):  # fmt: skip
        """Drive to ``goal``: through each (x, y) of ``waypoints`` (facing it, then translating), then
        one move_base per rotate / translate segment to ``goal``, each to its waypoint pose."""
        for k, (x, y) in enumerate(np.asarray(waypoints, np.float64).reshape(-1, 2)):
            heading = math.atan2(y - self.q[1], x - self.q[0])
            if math.hypot(x - self.q[0], y - self.q[1]) > (self.cfg.position_tol if position_tol is None else position_tol):
                self.base((x, y, heading), fraction, stage, f"{note} (waypoint {k + 1})", position_tol, ())
        goal = self.safety.check_base_pose(goal)
        v = self.safety.check_velocity("base_linear", fraction * self.safety.linear_cap)
        w = self.safety.check_velocity("base_angular", fraction * self.safety.angular_cap)
        pose = self.q[:3].copy()
        tol = self.cfg.position_tol if position_tol is None else position_tol
        segments = base_segments(pose, goal, position_tol=tol, heading_tol=self.cfg.heading_tol)
        for k, (kind, amount) in enumerate(segments):
            if kind == "rotate":
                pose = np.array([pose[0], pose[1], float(wrap_angle(pose[2] + amount))])
                nominal, what = abs(amount) / w, f"rotate {math.degrees(amount):+.1f} deg"
                if k == len(segments) - 1:
                    pose[2] = goal[2]  # the last rotation ends exactly at the goal heading
            else:
                # the one translation ends at the goal position (exactly: no accumulated round-off)
                pose = np.array([goal[0], goal[1], pose[2]])
                nominal, what = abs(amount) / v, f"translate {amount:+.3f} m"
            self.safety.check_base_pose(pose)
            timeout = self._timeout(nominal, f"move_base ({what})")
            args = {"x": float(pose[0]), "y": float(pose[1]), "theta": float(pose[2])}
            self.commands.append(
                Command("move_base", args, {"x": "m", "y": "m", "theta": "rad"}, {"linear": v, "angular": w}, timeout,
                        stage, f"{note}: {what}", {"linear": "m/s", "angular": "rad/s"})  # fmt: skip
            )
        if segments:
            self.q[:3] = pose


def plan_commands(
    plan, q_start: Sequence[float], *, safety: SafetyLimits, config: ExecutionConfig = ExecutionConfig(), robot=None
) -> list[Command]:
    """The ordered, safety-checked commands that execute ``plan`` from joint state ``q_start``.

    Raises `SafetyError` (nothing sent) if any command breaks a limit, `PlanExecutionError` for
    a plan that is not an executable Stretch 3 plan.
    """
    if robot is None:
        from joinjax.robots import load_robot

        robot = load_robot("stretch3")
    q_start = np.asarray(q_start, dtype=np.float64).reshape(-1)
    if q_start.shape != (len(STRETCH_JOINTS),):
        raise PlanExecutionError(f"q_start must hold the {len(STRETCH_JOINTS)} Stretch joints, got {q_start.shape[0]}")
    q_start = check_reading(q_start, safety)
    q_grasp, q_view = _check_plan(plan)
    q_pre, standoff, dq = pregrasp_configuration(plan, robot, config.standoff)
    cfg = config
    b = _Builder(q_start, safety, cfg)

    b.gripper("open_gripper", "prepare", "open before the approach")
    if cfg.point_head:
        head = {"joint_head_pan": q_view[_I["joint_head_pan"]], "joint_head_tilt": q_view[_I["joint_head_tilt"]]}
        b.joints("point_head", head, cfg.speed_fraction, "prepare", "aim the head at the target (Phase-2 view)")
    b.base(q_pre[:3], cfg.speed_fraction, "drive", "drive to the pre-grasp base pose")
    for joint, what in (("joint_lift", "set the lift"), ("joint_arm", "extend the arm")):
        b.joints("move_arm", {joint: q_pre[_I[joint]]}, cfg.speed_fraction, "reach", f"{what} (pre-grasp)")
    wrist = {j: q_grasp[_I[j]] for j in ("joint_wrist_yaw", "joint_wrist_pitch", "joint_wrist_roll")}
    b.joints("move_arm", wrist, cfg.speed_fraction, "reach", "orient the wrist")

    note = f"approach {standoff * 100:.1f} cm along {np.round(_approach_direction(plan), 3).tolist()}"
    if standoff < cfg.standoff - 1e-9:
        note += f" (standoff shortened from {cfg.standoff * 100:.1f} cm by the lift / arm limits)"
    n = cfg.approach_steps if standoff > 1e-9 else 0
    for k in range(1, n + 1):
        q_k = _offset(q_grasp, dq, standoff * (1.0 - k / n))
        step = f"{note}, step {k}/{n}"
        if abs(dq[0]) * standoff > 1e-6:
            b.base(q_k[:3], cfg.approach_speed_fraction, "approach", step, position_tol=1e-3)
        lift_arm = {j: q_k[_I[j]] for j in ("joint_lift", "joint_arm")}
        b.joints("move_arm", lift_arm, cfg.approach_speed_fraction, "approach", step)
    b.gripper("close_gripper", "grasp", "grasp")
    b.commands.append(Command("hand_back", stage="handback", note="control goes back to the operator (teleoperation)"))
    return b.commands


# --------------------------------------------------------------------------- execution
def run_command(command: Command, complement) -> None:
    """Send one `Command` to a `ComplementRobot`."""
    a, t = command.args, command.timeout
    if command.name == "open_gripper":
        complement.open_gripper(timeout=t)
    elif command.name == "close_gripper":
        complement.close_gripper(timeout=t)
    elif command.name == "point_head":
        velocity = {"joint_head_pan": command.speeds["joint_head_pan"], "joint_head_tilt": command.speeds["joint_head_tilt"]}
        complement.point_head(a["pan"], a["tilt"], timeout=t, velocity=velocity)
    elif command.name == "move_base":
        complement.move_base_to(
            (a["x"], a["y"], a["theta"]), timeout=t, linear_speed=command.speeds["linear"],
            angular_speed=command.speeds["angular"],
        )
    elif command.name == "move_arm":
        complement.move_arm(dict(a), timeout=t, velocity=dict(command.speeds))
    elif command.name == "hand_back":
        hand_back = getattr(complement, "hand_back", None)
        if hand_back is not None:
            hand_back()
    else:
        raise PlanExecutionError(f"unknown command {command.name!r}")


def run_commands(commands: Sequence[Command], complement, *, dry_run: bool = True,
                 log: Callable[[str], Any] = print, safety: SafetyLimits | None = None) -> list[Command]:  # fmt: skip
    """Log ``commands`` and, unless ``dry_run``, send them in order inside `stop_on_error`.

    With ``safety``, the robot's ``joint_state()`` is read before every command and checked by
    `check_reading`: a non-finite or out-of-range reading stops the robot and raises
    `RobotStateError` before the next command is sent.
    """
    commands = list(commands)
    header = "DRY RUN (nothing moves; pass dry_run=False / --execute to move)" if dry_run else "EXECUTING"
    log(f"{header}: {len(commands)} commands")
    if dry_run:
        for i, command in enumerate(commands, 1):
            log(f"  {i:2d}. [{command.stage}] {command.describe()}")
        return commands
    with stop_on_error(complement, log=log):
        for i, command in enumerate(commands, 1):
            if safety is not None:
                check_reading(complement.joint_state(), safety)
            log(f"  {i:2d}. [{command.stage}] {command.describe()}")
            run_command(command, complement)
    if any(c.name == "hand_back" for c in commands):
        log("control handed back to the operator")
    return commands


def execute_plan(
    plan,
    complement,
    *,
    safety: SafetyLimits,
    dry_run: bool = True,
    log: Callable[[str], Any] = print,
    config: ExecutionConfig = ExecutionConfig(),
    stages: Sequence[str] | None = None,
    robot=None,
) -> list[Command]:
    """Translate ``plan`` into commands and, unless ``dry_run`` (the default), execute them.

    The commands are built from the complement's current ``joint_state()`` and all checked
    against ``safety`` first: a `SafetyError` means nothing was sent. Each command is logged as
    it runs; any exception during execution calls ``complement.stop()`` and is re-raised.
    ``stages`` picks a subset of `STAGES`. Returns the commands (all of them in a dry run).
    """
    if stages is not None:
        unknown = set(stages) - set(STAGES)
        if unknown:
            raise ValueError(f"unknown stages {sorted(unknown)}; stages are {STAGES}")
    commands = plan_commands(plan, complement.joint_state(), safety=safety, config=config, robot=robot)
    if stages is not None:
        commands = [c for c in commands if c.stage in stages]
    return run_commands(commands, complement, dry_run=dry_run, log=log, safety=safety)


def drive_waypoints(drive, q_start: Sequence[float]) -> np.ndarray:
    """The intermediate (x, y) [k, 2] of the shortest drivable path from ``q_start``'s base
    position to ``drive.base_pose_world`` through ``drive.free_space`` (a `DriveResult`; the
    goal itself left out). An unrestricted map (the ``drive`` filter off) gives none.
    Raises `PlanExecutionError` when the start or the goal is off the map's drivable component
    (re-plan from where the robot is)."""
    from joinjax import free_space as fs

    free = getattr(drive, "free_space", None)
    start = np.asarray(q_start, np.float64).reshape(-1)[:2]
    goal = np.asarray(drive.base_pose_world, np.float64)[:2]
    if free is None or bool(np.all(np.asarray(free.drivable))):
        return np.zeros((0, 2))
    try:
        path = fs.shortest_path(free, start, goal)
    except fs.NoDrivePath as err:
        raise PlanExecutionError(f"drive: {err}; re-plan Phase 2 from the robot's current pose") from err
    return path[:-1]


def drive_commands(
    base_pose_world: Sequence[float], q_view: Sequence[float], q_start: Sequence[float], *, safety: SafetyLimits,
    config: ExecutionConfig = ExecutionConfig(), waypoints: Sequence[Sequence[float]] = (),
) -> list[Command]:
    """Phase 2's motion alone: aim the head as in ``q_view``, drive to ``base_pose_world``
    (through ``waypoints``, e.g. `drive_waypoints`, when given).

    For the robot flow of the paper: drive to the Phase-2 pose, take the close-range view there,
    plan Phase 3, then `execute_plan` the grasp (its drive stage is then a small correction).
    """
    q_view = np.asarray(q_view, dtype=np.float64).reshape(-1)
    if q_view.shape != (len(STRETCH_JOINTS),) or not np.all(np.isfinite(q_view)):
        raise PlanExecutionError(f"q_view must be {len(STRETCH_JOINTS)} finite joint values, got {q_view}")
    b = _Builder(check_reading(q_start, safety), safety, config)
    head = {"joint_head_pan": q_view[_I["joint_head_pan"]], "joint_head_tilt": q_view[_I["joint_head_tilt"]]}
    b.joints("point_head", head, config.speed_fraction, "prepare", "aim the head at the target (Phase-2 view)")
    b.base(base_pose_world, config.speed_fraction, "drive", "drive to the Phase-2 base pose", waypoints=waypoints)
    return b.commands


def execute_drive(
    base_pose_world, q_view, complement, *, safety: SafetyLimits, dry_run: bool = True,
    log: Callable[[str], Any] = print, config: ExecutionConfig = ExecutionConfig(),
    waypoints: Sequence[Sequence[float]] = (),
) -> list[Command]:
    """`drive_commands` from the complement's current state, run (or, by default, only logged)."""
    commands = drive_commands(base_pose_world, q_view, complement.joint_state(), safety=safety, config=config,
                              waypoints=waypoints)  # fmt: skip
    return run_commands(commands, complement, dry_run=dry_run, log=log, safety=safety)
