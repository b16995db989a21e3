"""`Plan`: what the JOIN planner returns, in plain numpy (JSON-serialisable with `to_dict`).

Frames are in the names: ``base_pose_world`` = (x, y, theta) of the complement base in the
world; ``T_world_grasp`` / ``T_base_grasp`` the selected gripper pose (``link_grasp_center``) in
the world and in the complement base frame at ``base_pose_world``; ``q_grasp`` the complement's
full joint vector (its base joints included) that realises it, i.e. q*.
"""

from __future__ import annotations

import difflib
import json
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from joinjax import untrusted
from joinjax.errors import JoinError


class PlanFileError(JoinError, ValueError):
    """A plan file that cannot be read or written, or a field of it that does not validate.

    Attributes: ``path`` (the file), ``field`` (the offending field, or ``None``).
    """

    def __init__(self, message: str, *, field: str | None = None, path: str | None = None):
        self.field = field
        self.path = path
        super().__init__(message)

    def __reduce__(self):
        return (_rebuild_plan_error, (self.args[0], self.field, self.path))


def _rebuild_plan_error(message, field, path):
    return PlanFileError(message, field=field, path=path)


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

    def save(self, path: str | Path, *, inside: str | Path | None = None) -> Path:
        """Write the plan as JSON atomically (a per-process temporary file, then a rename; the
        temporary file is removed on failure). Non-finite numbers are written as ``null``.

        ``inside``: the folder ``path`` (relative to it) must stay in; without it a path with a
        ``..`` component is refused (it would leave the run folder it was joined to).

        Raises:
            PlanFileError: the path leaves its folder, its folder cannot be created (a file is in
                the way, no permission) or the write fails; the message names the path.
        """
        try:
            if inside is not None:
                path = untrusted.resolve_inside(inside, path, what="plan path")
            elif ".." in untrusted.check_path(path, what="plan file").parts:
                raise untrusted.InputError(
                    f"plan path {str(path)!r} has a '..' component; give a path inside the run folder",
                    field="out",
                )  # fmt: skip
            text = json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"
            return untrusted.atomic_write_text(path, text, what="plan file")
        except untrusted.InputError as err:
            raise PlanFileError(str(err), field=err.field, path=str(path)) from None

    @staticmethod
    def load(path: str | Path) -> "Plan":
        """Read a plan file written by `save`, checked field by field (`Plan.from_dict`).

        Raises:
            PlanFileError: unreadable / truncated / not JSON, an unknown or missing field, a
                string where a number belongs, a wrong shape, a non-finite value or a transform
                that is not rigid; the message names the file and the field.
        """
        source = str(path)
        try:
            data = untrusted.load_json(untrusted.read_text(path, what="plan file"), source=source)
        except untrusted.InputError as err:
            raise PlanFileError(str(err), field=err.field, path=source) from None
        return Plan.from_dict(data, source=source)

    @staticmethod
    def from_dict(data: Any, *, source: str = "plan") -> "Plan":
        """A `Plan` from `to_dict`'s output, validated (see `load`)."""
        return Plan(**_validated(data, source))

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
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None  # JSON has no NaN / inf; null reads back as NaN
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


# ---------------------------------------------------------------------------- validation
_VECTORS = {"p_world_target": 3, "p_world_target_refined": 3, "base_pose_world": 3, "approach_world": 3}
_OPTIONAL_VECTORS = {"d_world_linear": 3, "d_world_angular": 3}
_JOINTS = ("q_view", "q_grasp")
_TRANSFORMS = ("T_world_grasp", "T_base_grasp")
_STRINGS = ("task", "mode", "motion_type", "target_description")
_RIGID_TOL = 1e-4


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _array(value: Any, shape: tuple[int, ...], name: str, source: str) -> np.ndarray:
    def bad(what: str) -> PlanFileError:
        return PlanFileError(f"{source}: {name}: expected {what}, got {untrusted.short_repr(value)}", field=name, path=source)

    def flat(v: Any, depth: int) -> list:
        if depth == 0:
            if not _number(v):
                raise bad("numbers (not strings, booleans or null)")
            return [v]
        if not isinstance(v, list):
            raise bad(f"a nested list of shape {list(shape)}")
        return [x for item in v for x in flat(item, depth - 1)]

    numbers = flat(value, len(shape))
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (ValueError, OverflowError):
        raise bad(f"numbers of shape {list(shape)}") from None
    if arr.shape != shape and not (shape == (-1,) and arr.ndim == 1):
        raise bad(f"shape {list(shape)} (got {list(arr.shape)})")
    if len(numbers) != arr.size or not np.all(np.isfinite(arr)):
        raise bad("finite numbers")
    return arr


def _check_rigid(T: np.ndarray, name: str, source: str) -> None:
    R = T[:3, :3]
    ok = (np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], atol=_RIGID_TOL)
          and np.allclose(R.T @ R, np.eye(3), atol=_RIGID_TOL) and abs(np.linalg.det(R) - 1.0) < _RIGID_TOL)  # fmt: skip
    if not ok:
        raise PlanFileError(f"{source}: {name}: expected a rigid transform (orthonormal rotation, det +1, "
                            "bottom row [0, 0, 0, 1])", field=name, path=source)  # fmt: skip


def _validated(data: Any, source: str) -> dict:
    if not isinstance(data, dict):
        raise PlanFileError(f"{source}: a plan must be a JSON object, got {type(data).__name__}", path=source)
    names = [f.name for f in fields(Plan) if f.name != "extras"]
    required = [f.name for f in fields(Plan) if f.name not in ("extras", "joint_names")]
    for key in data:
        if key not in names:
            close = difflib.get_close_matches(str(key), names, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise PlanFileError(f"{source}: unknown field {untrusted.short_repr(key)}{hint}; valid: {', '.join(names)}",
                                field=str(key), path=source)  # fmt: skip
    missing = [k for k in required if k not in data]
    if missing:
        raise PlanFileError(f"{source}: missing field(s) {', '.join(missing)}", field=missing[0], path=source)
    out: dict[str, Any] = {}
    for key in _STRINGS:
        if not isinstance(data[key], str):
            raise PlanFileError(f"{source}: {key}: expected a string, got {untrusted.short_repr(data[key])}",
                                field=key, path=source)  # fmt: skip
        out[key] = data[key]
    for key, n in _VECTORS.items():
        out[key] = _array(data[key], (n,), key, source)
    for key, n in _OPTIONAL_VECTORS.items():
        out[key] = None if data[key] is None else _array(data[key], (n,), key, source)
    for key in _JOINTS:
        out[key] = _array(data[key], (-1,), key, source)
    if out["q_view"].shape != out["q_grasp"].shape:
        raise PlanFileError(f"{source}: q_view has {out['q_view'].size} joints but q_grasp {out['q_grasp'].size}",
                            field="q_view", path=source)  # fmt: skip
    for key in _TRANSFORMS:
        out[key] = _array(data[key], (4, 4), key, source)
        _check_rigid(out[key], key, source)
    joint_names = data.get("joint_names", [])
    if not (isinstance(joint_names, list) and all(isinstance(n, str) for n in joint_names)):
        raise PlanFileError(f"{source}: joint_names: expected a list of strings", field="joint_names", path=source)
    if joint_names and len(joint_names) != out["q_grasp"].size:
        raise PlanFileError(f"{source}: joint_names has {len(joint_names)} names but q_grasp {out['q_grasp'].size} values",
                            field="joint_names", path=source)  # fmt: skip
    out["joint_names"] = tuple(joint_names)

    def mapping(key: str, check) -> dict:
        value = data[key]
        if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
            raise PlanFileError(f"{source}: {key}: expected an object", field=key, path=source)
        return {k: check(f"{key}.{k}", v) for k, v in value.items()}

    def score(name: str, v: Any) -> float:
        if v is None:
            return float("nan")  # written for a non-finite score
        try:
            value = float(v) if _number(v) else None
        except OverflowError:  # a 400-digit integer
            value = None
        if value is None or not math.isfinite(value):  # 1e400 parses as inf; save writes null for it
            raise PlanFileError(f"{source}: {name}: expected a finite number (a float64) or null, got "
                                f"{untrusted.short_repr(v)}", field=name, path=source)  # fmt: skip
        return value

    def count(name: str, v: Any) -> int:
        if not (isinstance(v, int) and not isinstance(v, bool) and v >= 0):
            raise PlanFileError(f"{source}: {name}: expected a count (integer >= 0), got {untrusted.short_repr(v)}",
                                field=name, path=source)  # fmt: skip
        return v

    out["scores"] = mapping("scores", score)
    out["timings"] = mapping("timings", score)
    out["counts"] = mapping("counts", lambda name, v: {k: count(f"{name}.{k}", c) for k, c in _obj(v, name, source).items()})
    return out


def _obj(v: Any, name: str, source: str) -> dict:
    if not isinstance(v, dict):
        raise PlanFileError(f"{source}: {name}: expected an object", field=name, path=source)
    return v
