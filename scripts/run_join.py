#!/usr/bin/env python
"""JOIN on the robots: read the anchor, look, plan, confirm, drive and grasp, hand back.

    # on the Stretch's computer, the Gen3 on the network (dry run: prints what it would do)
    python scripts/run_join.py --task "Help lift the box onto the cutting board" \\
        --anchor-ip 192.168.1.10 --anchor-pose 1.2 -0.4 0.6 90
    # the same, moving the robot after y/N prompts (--yes skips them)
    python scripts/run_join.py ... --execute
    # in simulation: the MuJoCo stand-ins on a scene (joinjax.scene)
    python scripts/run_join.py --sim box_lift --execute --yes

Steps (paper Section 4):
  1. read the anchor's joint angles (Kortex, read-only) and the Stretch's joint state;
  2. build the planner (`joinjax.planner.JoinPlanner`) with JAX's persistent compilation cache
     (``--cache-dir``, default ~/.cache/joinjax/jax), so that after the first run the compiled
     phases load from disk at start-up (``warmup()`` is called when the planner has one);
  3. capture the head RGB-D view and plan Phases 1-2 (target, motion prior, base pose);
  4. Phase 3 needs the close-range view AT the Phase-2 pose. On hardware, a dry run stops here
     and prints the drive; ``--execute`` asks, drives there, looks, plans the grasp, prints the
     plan, asks again, then reaches, approaches and grasps. In --sim the scene renders the close
     view, so a dry run prints the whole plan;
  5. hand control back to the operator, print that, and exit (the robot keeps its grasp).

Every command is checked against the safety limits before anything moves (joint limits,
velocity caps, the ``--workspace`` box, a per-motion timeout); any error stops the robot.
Hardware SDKs (stretch_body, kortex_api, pyrealsense2) are imported only on the hardware path.
Frames: the planner's world frame is the Stretch's odometry frame (its pose when stretch_body
started); ``--anchor-pose`` is the Gen3 base in that frame, measured for the session, and
``--obstacles`` a JSON obstacle model in it (see `load_obstacles`).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

DEFAULT_CACHE = Path(os.environ.get("JOINJAX_JAX_CACHE", "~/.cache/joinjax/jax")).expanduser()


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="\n\n".join(__doc__.split("\n\n")[1:]))  # fmt: skip
    where = p.add_argument_group("robots")
    where.add_argument("--sim", metavar="SCENE", help="run on a simulated scene (MuJoCo stand-ins) instead of hardware")
    where.add_argument("--seed", type=int, default=0, help="scene seed (--sim)")
    where.add_argument("--anchor-ip", default="192.168.1.10", help="Kinova Gen3 address (Kortex, read-only)")
    where.add_argument("--anchor-user", default="admin")
    where.add_argument("--anchor-password", default=os.environ.get("JOINJAX_KORTEX_PASSWORD", "admin"),
                       help="Kortex password (default $JOINJAX_KORTEX_PASSWORD or admin)")  # fmt: skip
    where.add_argument("--anchor-pose", nargs=4, type=float, metavar=("X", "Y", "Z", "YAW_DEG"),
                       help="Gen3 base pose in the Stretch odometry frame (m, m, m, deg); required on hardware")  # fmt: skip
    where.add_argument("--obstacles", metavar="OBSTACLES.json", help="obstacle boxes / capsules (world frame) for Phase 2")
    task = p.add_argument_group("task")
    task.add_argument("--task", help="the task text tau (default in --sim: the scene's)")
    task.add_argument("--replay", metavar="DIR", help="answer Phase 1 from recorded VLM exchanges instead of Gemini / the oracle")
    task.add_argument("--plan", metavar="PLAN.json", help="execute a saved plan instead of planning")
    task.add_argument("--save-plan", metavar="PLAN.json", help="write the plan as JSON")
    run = p.add_argument_group("execution")
    run.add_argument("--execute", action="store_true", help="move the robot (default: dry run, nothing moves)")
    run.add_argument("--yes", action="store_true", help="do not ask for confirmation before moving")
    run.add_argument("--workspace", nargs=4, type=float, metavar=("XMIN", "YMIN", "XMAX", "YMAX"), default=None,
                     help="box the base must stay in (m, world frame; default: a 6 m square around the odometry "
                          "origin, in --sim the scene's floor)")  # fmt: skip
    run.add_argument("--speed", type=float, default=0.5, help="commanded speed as a fraction of the caps (0, 1]")
    run.add_argument("--standoff", type=float, default=0.10, help="pre-grasp distance along the approach (m)")
    run.add_argument("--motion-timeout", type=float, default=60.0, help="the longest any one motion may take (s)")
    run.add_argument("--cache-dir", type=Path, default=DEFAULT_CACHE, help="JAX persistent compilation cache")
    return p


def configure_jax_cache(cache_dir: Path) -> None:
    """JAX's persistent compilation cache in ``cache_dir``: later start-ups load the compiled planner."""
    import jax

    cache_dir = Path(cache_dir).expanduser()
    cache_dir.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(cache_dir))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)


def T_from_pose(x: float, y: float, z: float, yaw_deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    return np.array([[c, -s, 0.0, x], [s, c, 0.0, y], [0.0, 0.0, 1.0, z], [0.0, 0.0, 0.0, 1.0]])


def load_obstacles(path: str | None, log):
    """A `CollisionWorld` from JSON ``{"boxes": [{"center": [3], "half": [3], "yaw_deg": a, "group": g}],
    "capsules": [{"a": [3], "b": [3], "radius": r, "group": g}]}`` (world frame, m; group one of
    `joinjax.collision.GROUPS`, default "environment"); no file: an empty world, with a warning."""
    from joinjax.collision import CollisionWorld

    if path is None:
        log("WARNING: no --obstacles: Phase 2 checks the base pose against no obstacle")
        return CollisionWorld.empty()
    data = json.loads(Path(path).read_text())
    boxes = []
    for b in data.get("boxes", []):
        c, s = math.cos(math.radians(b.get("yaw_deg", 0.0))), math.sin(math.radians(b.get("yaw_deg", 0.0)))
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        boxes.append((np.asarray(b["center"], float), R, np.asarray(b["half"], float), b.get("group", "environment")))
    capsules = [(np.asarray(c["a"], float), np.asarray(c["b"], float), float(c["radius"]), c.get("group", "environment"))
                for c in data.get("capsules", [])]  # fmt: skip
    return CollisionWorld.build(boxes=boxes, capsules=capsules)


# --------------------------------------------------------------------------- robots
def make_robots(args, log) -> dict[str, Any]:
    """``{"complement", "anchor", "world", "T_world_anchor_base", "safety"}`` for --sim or the hardware."""
    from joinjax.hardware import KortexAnchorAdapter, MujocoAnchor, MujocoComplement, RealSenseCamera, StretchBodyAdapter

    if args.sim:
        from joinjax.scene import build_world

        world = build_world(args.sim, seed=args.seed)
        if args.workspace is None:  # the scene's floor, centred on the world origin
            fx, fy = world.scene.room.floor_size
            args.workspace = (-fx / 2, -fy / 2, fx / 2, fy / 2)
        safety = make_safety(args)
        complement = MujocoComplement.from_world(world, safety=safety, speed_fraction=args.speed)
        return {"complement": complement, "anchor": MujocoAnchor.from_world(world), "world": world,
                "T_world_anchor_base": world.T_world_anchor_base, "safety": safety}  # fmt: skip
    if args.anchor_pose is None:
        raise SystemExit("--anchor-pose X Y Z YAW_DEG is required on hardware: where the Gen3 base stands in odometry")
    safety = make_safety(args)
    anchor = KortexAnchorAdapter(args.anchor_ip, username=args.anchor_user, password=args.anchor_password)
    complement = StretchBodyAdapter(safety=safety, camera=RealSenseCamera(), speed_fraction=args.speed, log=log)
    return {"complement": complement, "anchor": anchor, "world": None,
            "T_world_anchor_base": T_from_pose(*args.anchor_pose), "safety": safety}  # fmt: skip


def make_safety(args):
    from joinjax.hardware import SafetyLimits

    workspace = (-3.0, -3.0, 3.0, 3.0) if args.workspace is None else tuple(args.workspace)
    return SafetyLimits.for_stretch(workspace=workspace, motion_timeout=args.motion_timeout)


# --------------------------------------------------------------------------- planning
def make_annotator(args, robots):
    """Phase 1's annotator: recorded exchanges with --replay, the scene's oracle in --sim, else Gemini."""
    from joinjax.vlm import ReplayAnnotator

    if args.replay:
        return ReplayAnnotator.from_dir(args.replay)
    if robots.get("world") is not None:
        from joinjax.scene import OracleAnnotator

        return OracleAnnotator(robots["world"])
    from joinjax.vlm import GeminiAnnotator

    return GeminiAnnotator()


def make_planner(log):
    """``JoinPlanner(PlannerConfig())``, compiled now by its ``warmup()`` when it has one."""
    from joinjax.planner import JoinPlanner, PlannerConfig

    planner = JoinPlanner(PlannerConfig())
    if hasattr(planner, "warmup"):
        t0 = time.perf_counter()
        planner.warmup()
        log(f"planner compiled in {time.perf_counter() - t0:.1f} s")
    return planner


def observe(args, robots, task: str):
    """One Observation at the complement's current state: the scene's in --sim, else the robots'."""
    from joinjax.hardware import observe_robots

    q_now = robots["complement"].joint_state()
    if robots.get("world") is not None:
        return robots["world"].observe(q_now)
    return observe_robots(robots["complement"], robots["anchor"], task=task, T_world_anchor_base=robots["T_world_anchor_base"])


def close_view_configuration(q_now, q_view) -> np.ndarray:
    """Where the close-range view is taken: the Phase-2 base pose and head aim of ``q_view``, the
    arm as it is now (stowed). ``q_view``'s own arm reaches for the target and would hide it."""
    q = np.asarray(q_now, dtype=np.float64).copy()
    q[:3], q[8:] = q_view[:3], q_view[8:]
    return q


# --------------------------------------------------------------------------- main
def main(argv=None, *, robots: dict | None = None, planner=None, annotator=None,
         confirm: Callable[[str], str] = input, log: Callable[[str], Any] = print) -> int:  # fmt: skip
    """Run the script; ``robots`` / ``planner`` / ``annotator`` / ``confirm`` are injectable (tests).
    Returns the exit status: 0 done (or dry run), 1 refused or not confirmed, 2 an error."""
    args = build_parser().parse_args(argv)
    if not 0 < args.speed <= 1:
        raise SystemExit(f"--speed must be in (0, 1], got {args.speed}")
    from joinjax.errors import JoinError
    from joinjax.plan import Plan
    from joinjax.hardware import ExecutionConfig, SafetyError, drive_waypoints, execute_drive, execute_plan

    def confirmed(question: str) -> bool:
        return args.yes or confirm(f"{question} [y/N] ").strip().lower() in ("y", "yes")

    try:
        robots = robots if robots is not None else make_robots(args, log)
        complement, anchor, world = robots["complement"], robots["anchor"], robots.get("world")
        safety = robots.get("safety") or make_safety(args)
        config = ExecutionConfig(standoff=args.standoff, speed_fraction=args.speed,
                                 approach_speed_fraction=min(args.speed, 0.5) / 2)  # fmt: skip
        log("anchor joints (deg): " + ", ".join(f"{v:+.1f}" for v in np.degrees(anchor.joint_angles())))
        log("complement joints: " + ", ".join(f"{v:+.3f}" for v in complement.joint_state()))

        if args.plan:
            plan = Plan.load(args.plan)
            log(f"plan loaded from {args.plan}")
        else:
            configure_jax_cache(args.cache_dir)
            task = args.task or (world.task if world is not None else None)
            if not task:
                raise SystemExit("--task is required on hardware")
            annotator = annotator if annotator is not None else make_annotator(args, robots)
            planner = planner if planner is not None else make_planner(log)
            obstacles = world.collision_world(include_target=True) if world is not None else load_obstacles(args.obstacles, log)
            wide = observe(args, robots, task)
            t0 = time.perf_counter()
            drive = planner.drive(wide, obstacles=obstacles, annotator=annotator)
            x, y, th = drive.base_pose_world
            log(f"Phases 1-2 in {time.perf_counter() - t0:.2f} s: drive to x={x:+.3f} m y={y:+.3f} m "
                f"theta={math.degrees(th):+.1f} deg")  # fmt: skip
            if world is not None:  # simulation renders the close view where the robot would take it
                close = world.observe(close_view_configuration(complement.joint_state(), drive.q_view))
            else:  # a robot has to be there to look; it drives the path Phase 2's drive filter checked
                via = drive_waypoints(drive, complement.joint_state())
                execute_drive(drive.base_pose_world, drive.q_view, complement, safety=safety, dry_run=True, log=log,
                              config=config, waypoints=via)  # fmt: skip
                if not args.execute:
                    log("dry run: nothing moved. Phase 3 needs the close-range view at this pose: "
                        "pass --execute to drive there, look, and plan the grasp.")  # fmt: skip
                    return 0
                if not confirmed("Drive to the Phase-2 pose and look?"):
                    log("not confirmed: nothing moved.")
                    return 1
                execute_drive(drive.base_pose_world, drive.q_view, complement, safety=safety, dry_run=False, log=log,
                              config=config, waypoints=via)  # fmt: skip
                close = observe(args, robots, task)
            plan = planner.grasp(close, drive, annotator=annotator)
        if args.save_plan:
            log(f"plan written to {plan.save(args.save_plan)}")
        log(plan.summary())

        execute_plan(plan, complement, safety=safety, dry_run=True, log=log, config=config)
        if not args.execute:
            log("dry run: nothing moved. Pass --execute to drive and grasp.")
            return 0
        if not confirmed("Move the robot through these commands?"):
            log("not confirmed: nothing moved.")
            return 1
        execute_plan(plan, complement, safety=safety, dry_run=False, log=log, config=config)
        if hasattr(complement, "site_pose"):
            err = np.linalg.norm(complement.site_pose("link_grasp_center")[:3, 3] - plan.T_world_grasp[:3, 3])
            log(f"simulated grasp frame {err * 1000:.1f} mm from the planned one")
        log("JOIN done: control is handed back to the operator (teleoperate from here).")
        return 0
    except SafetyError as exc:
        log(f"REFUSED (nothing was sent for this command): {exc}")
        return 1
    except JoinError as exc:
        log(f"ERROR: {type(exc).__name__}: {exc}")
        return 2


if __name__ == "__main__":
    sys.exit(main())
