"""`Plan`: what the JOIN planner returns, in plain numpy (JSON-serialisable with `to_dict`).

Frames are in the names: ``base_pose_world`` = (x, y, theta) of the complement base in the
world; ``T_world_grasp`` / ``T_base_grasp`` the selected gripper pose (``link_grasp_center``) in
the world and in the complement base frame at ``base_pose_world``; ``q_grasp`` the complement's
full joint vector (its base joints included) that realises it, i.e. q*.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Plan:
    task: str
    mode: str  # "same_object" | "different_object"
    motion_type: str
    target_description: str
    p_world_target: np.ndarray  # [3] Phase-1 target (wide view)
    p_world_target_refined: np.ndarray  # [3] Phase-3 target (close view), the grasp position
    d_world_linear: np.ndarray | None  # [3] task direction, world frame
    d_world_angular: np.ndarray | None  # [3] task rotation axis, world frame
    base_pose_world: np.ndarray  # [3] (x, y, theta): where the complement drives (Phase 2)
    q_view: np.ndarray  # [nq] reach configuration with the head aimed at p* (Phase 2)
    T_world_grasp: np.ndarray  # [4, 4]
    T_base_grasp: np.ndarray  # [4, 4]
    q_grasp: np.ndarray  # [nq] q*: includes any virtual base motion of Phase 3
    approach_world: np.ndarray  # [3] unit approach direction of the selected grasp
    scores: dict[str, float]  # S, S_d, S_oee, S_obase, w_dir_v, w_dir_w, w_cmb, sigma, w_task
    counts: dict[str, dict[str, int]]  # per phase: how many candidates each filter removed
    timings: dict[str, float]  # seconds per phase and in total
    joint_names: tuple[str, ...] = ()
    extras: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)  # full arrays

    def to_dict(self) -> dict:
        """JSON-ready dictionary (arrays as lists; ``extras`` left out)."""
        out = {}
        for key, value in asdict(self).items():
            if key == "extras":
                continue
            out[key] = _jsonable(value)
        return out

    def save(self, path: str | Path) -> Path:
        """Write the plan as JSON (atomically: a temporary file, then a rename)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps(self.to_dict(), indent=2) + "\n")
        tmp.replace(path)
        return path

    @staticmethod
    def load(path: str | Path) -> "Plan":
        data = json.loads(Path(path).read_text())
        arrays = {"p_world_target", "p_world_target_refined", "d_world_linear", "d_world_angular", "base_pose_world",
                  "q_view", "T_world_grasp", "T_base_grasp", "q_grasp", "approach_world"}  # fmt: skip
        for key in arrays:
            if data.get(key) is not None:
                data[key] = np.asarray(data[key], dtype=float)
        data["joint_names"] = tuple(data.get("joint_names", ()))
        return Plan(**data)

    def summary(self) -> str:
        """A few human-readable lines."""
        x, y, th = self.base_pose_world
        s = self.scores
        lines = [
            f"task: {self.task!r}  ({self.mode}, {self.motion_type}; target: {self.target_description})",
            f"drive to  x={x:+.3f} m  y={y:+.3f} m  theta={np.degrees(th):+.1f} deg   "
            f"S={s.get('S', float('nan')):.3f} (S_d={s.get('S_d', float('nan')):.3f}, "
            f"S_oee={s.get('S_oee', float('nan')):.3f}, S_obase={s.get('S_obase', float('nan')):.3f})",
            f"grasp at  {np.array2string(self.T_world_grasp[:3, 3], precision=3)} (world), approach "
            f"{np.array2string(self.approach_world, precision=2)}   w_task={s.get('w_task', float('nan')):.4f} "
            f"(w_cmb={s.get('w_cmb', float('nan')):.4f}, sigma={s.get('sigma', float('nan')):.3f})",
            "q*: " + ", ".join(f"{n}={v:+.3f}" for n, v in zip(self.joint_names, self.q_grasp)),
        ]
        for phase, counts in self.counts.items():
            lines.append(f"{phase}: " + ", ".join(f"{k}={v}" for k, v in counts.items()))
        lines.append("time: " + ", ".join(f"{k}={v * 1e3:.1f} ms" for k, v in self.timings.items()))
        return "\n".join(lines)


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value
