"""Range checks of the planner's settings, run when a `PlannerConfig` is constructed.

Each rule names its field (``planner.base_pose.spacing``) and what would be valid, and every
failure is a `ConfigError`. What is refused (see ``docs/inputs.md``):

* non-finite numbers (NaN / inf) anywhere;
* integer fields given anything but an ``int`` (``n_headings=2.5``, ``True``, ``"12"``);
* negative iteration counts, tolerances, damping, margins; ``n_seeds`` and the other counts
  below 1; ``min_depth >= max_depth``; a depth window that is not odd;
* a free-space map of more than `MAX_FREE_SPACE_SIZE` cells per side;
* a Phase-2 grid of more than `MAX_GRID_CANDIDATES` candidates (``spacing`` too small for the
  ``extent``), a Phase-3 candidate set of more than `MAX_GRASP_CANDIDATES`;
* weights that are negative, non-finite or all zero.

Weights that do not sum to 1 are NORMALISED (w / sum w) with a logged note: S is a weighted
sum whose argmax does not depend on the scale, and the paper's weights are on the simplex, so
the normalised weights give the same base pose and scores on the paper's scale.
"""

from __future__ import annotations

import functools
import logging
import math
from collections.abc import Callable
from dataclasses import fields
from typing import Any

from joinjax.errors import JoinError

__all__ = ["ConfigError", "MAX_FREE_SPACE_SIZE", "MAX_GRID_CANDIDATES", "MAX_GRASP_CANDIDATES", "check_base_pose_config",
           "check_grasp_config", "check_planner_config", "check_planner_dict", "check_weights", "checked_settings"]

log = logging.getLogger(__name__)

#: most Phase-2 candidates (n_xy^2 x n_headings) one solve may evaluate; the default grid has 5,292
MAX_GRID_CANDIDATES = 1_000_000
#: most Phase-3 candidates (n_directions x n_rolls)
MAX_GRASP_CANDIDATES = 65_536
#: most cells per side of the free-space map (FreeSpaceConfig.size; default 256): 6 m around the
#: start at 2048 cells is ~6 mm a cell, and the map costs size^2 cells of host and device memory
MAX_FREE_SPACE_SIZE = 2048
#: range of the sum of per-call weights (`check_weights`, kept on the caller's scale): S = w . s
#: is float32 in the planner, so a larger sum overflows and a smaller one loses S to underflow
MIN_WEIGHT_SUM, MAX_WEIGHT_SUM = 1e-30, 1e30


class ConfigError(JoinError, ValueError):
    """A setting out of its range, of the wrong kind or unknown (planner, method, execution,
    noise: `joinjax.settings.from_mapping`); ``field`` is its dotted path."""

    def __init__(self, message: str, *, field: str):
        self.field = field
        super().__init__(f"{field}: {message}")

    def __reduce__(self):
        return (_rebuild, (self.args[0], self.field))


def _rebuild(message: str, field: str) -> ConfigError:
    err = ConfigError.__new__(ConfigError)
    err.field = field
    ValueError.__init__(err, message)
    return err


def _is_real(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _real(where: str, value: Any, *, lo: float | None = None, hi: float | None = None,
          lo_open: bool = False) -> float:  # fmt: skip
    if not _is_real(value):
        raise ConfigError(f"expected a number, got {value!r:.60}", field=where)
    if not math.isfinite(value):
        raise ConfigError(f"must be finite, got {value}", field=where)
    if lo is not None and (value <= lo if lo_open else value < lo):
        raise ConfigError(f"must be {'>' if lo_open else '>='} {lo:g}, got {value}", field=where)
    if hi is not None and value > hi:
        raise ConfigError(f"must be <= {hi:g}, got {value}", field=where)
    return float(value)


def _int(where: str, value: Any, *, lo: int, hi: int | None = None) -> int:
    if not isinstance(value, int) or isinstance(value, bool):
        raise ConfigError(f"expected an integer, got {value!r:.60} ({type(value).__name__})", field=where)
    if value < lo:
        raise ConfigError(f"must be >= {lo}, got {value}", field=where)
    if hi is not None and value > hi:
        raise ConfigError(f"must be <= {hi:,} (a size that sets array shapes and host loops), got {value:,}", field=where)
    return value


#: upper bounds of the sizes that set array shapes or host loops (a typo of 10**7 would allocate
#: gigabytes before anything failed): IK seeds per grasp, cloud points, rollout waypoints, IK steps
MAX_SEEDS, MAX_POINTS, MAX_ROLLOUT_STEPS, MAX_ITERATIONS = 256, 1 << 20, 4096, 10_000

# field -> rule; ("real", lo, lo_open) / ("int", lo) / ("int", lo, hi)
_BASE_RULES = {
    "extent": ("real", 0.0, True), "spacing": ("real", 0.0, True), "n_headings": ("int", 1),
    "delta_star": ("real", 0.0, False), "sigma_d": ("real", 0.0, True), "reach_tol": ("real", 0.0, True),
    "ik_iterations": ("int", 0, MAX_ITERATIONS), "ik_damping_floor": ("real", 0.0, False),
    "head_iterations": ("int", 0, MAX_ITERATIONS),
    "margin": ("real", 0.0, False), "image_margin": ("real", 0.0, False), "min_depth": ("real", 0.0, False),
    "max_depth": ("real", 0.0, True), "refine_top_k": ("int", 1), "refine_steps": ("int", 0),
    "refine_lr": ("real", 0.0, True),
}  # fmt: skip
_GRASP_RULES = {
    "n_directions": ("int", 1), "n_rolls": ("int", 1), "roll_range": ("real", 0.0, True), "n_seeds": ("int", 1, MAX_SEEDS),
    "point_bucket": ("int", 1, MAX_POINTS), "open_width": ("real", 0.0, True), "collision_margin": ("real", 0.0, False),
    "max_colliding_points": ("int", 0), "ik_iterations": ("int", 0, MAX_ITERATIONS),
    "rollout_steps": ("int", 1, MAX_ROLLOUT_STEPS), "ik_damping": ("real", 0.0, False),
    "rot_weight": ("real", 0.0, False), "pos_tol": ("real", 0.0, True), "rot_tol": ("real", 0.0, True),
    "runway_t": ("real", 0.0, True), "runway_damping": ("real", 0.0, False),
    "base_margin": ("real", 0.0, False), "base_runway_step": ("real", 0.0, True), "arm_margin": ("real", 0.0, False),
    "rollout_damping": ("real", 0.0, False), "rollout_pos_tol": ("real", 0.0, False),
    "rollout_rot_tol": ("real", 0.0, False), "rollout_regrasp_span": ("real", 0.0, True),
}  # fmt: skip
_FREE_SPACE_RULES = {
    "size": ("int", 8), "resolution": ("real", 0.0, True), "margin": ("real", 0.0, False),
    "padding": ("real", 0.0, False), "max_range": ("real", 0.0, True),
}  # fmt: skip
_TOP_RULES = {
    "n_boxes": ("int", 0), "n_capsules": ("int", 0), "n_body_boxes": ("int", 0), "n_body_capsules": ("int", 0),
    "depth_window": ("int", 1), "tool_offset": ("real", 0.0, False),
}  # fmt: skip


def _apply(obj: Any, rules: dict, where: str) -> None:
    values = dict(obj) if isinstance(obj, dict) else {f.name: getattr(obj, f.name) for f in fields(obj)}
    for name, rule in rules.items():
        if name not in values:  # not given, or a field another version of the config does not have
            continue
        value = values[name]
        if rule[0] == "int":
            _int(f"{where}.{name}", value, lo=rule[1], hi=rule[2] if len(rule) > 2 else None)
        else:
            _real(f"{where}.{name}", value, lo=rule[1], lo_open=rule[2])


def _weights(where: str, weights: Any) -> tuple[float, float, float]:
    if not isinstance(weights, (tuple, list)) or len(weights) != 3:
        raise ConfigError(f"expected three weights (w_d, w_oee, w_obase), got {weights!r:.80}", field=where)
    w = tuple(_real(f"{where}[{i}]", v, lo=0.0) for i, v in enumerate(weights))
    total = sum(w)
    if total <= 0.0:
        raise ConfigError("all three weights are zero: S would be 0 for every candidate; give at least one > 0",
                          field=where)  # fmt: skip
    if not math.isfinite(total):  # the sum overflowed (1e308 each): scale by the largest weight first
        largest = max(w)
        w = tuple(v / largest for v in w)
        total = sum(w)
    if abs(total - 1.0) > 1e-9:
        normalised = tuple(v / total for v in w)
        log.info("%s = %s sum to %g, not 1: normalised to %s", where, w, total, tuple(round(v, 6) for v in normalised))
        return normalised
    return w


def check_weights(weights: Any, where: str = "weights") -> None:
    """Phase-2 weights given per call (``JoinPlanner.plan(weights=...)``, a list or an array)
    checked as the config's are: three finite numbers >= 0, not all zero, summing to at most
    `MAX_WEIGHT_SUM` and at least `MIN_WEIGHT_SUM` (float32's range). Not normalised (the
    caller's scale of S is kept).

    Raises:
        ConfigError: naming ``where`` (``weights[i]`` for one value).
    """
    values = weights.tolist() if hasattr(weights, "tolist") else weights
    if not isinstance(values, (tuple, list)) or len(values) != 3:
        raise ConfigError(f"expected three weights (w_d, w_oee, w_obase), got {weights!r:.80}", field=where)
    total = sum(_real(f"{where}[{i}]", v, lo=0.0) for i, v in enumerate(values))
    if total <= 0.0:
        raise ConfigError("all three weights are zero: S would be 0 for every candidate; give at least one > 0",
                          field=where)  # fmt: skip
    if not MIN_WEIGHT_SUM <= total <= MAX_WEIGHT_SUM:  # S = w . s is computed in float32
        raise ConfigError(f"the weights sum to {total:g}, outside [{MIN_WEIGHT_SUM:g}, {MAX_WEIGHT_SUM:g}]: S is "
                          "computed in float32 (range ~1e-38 .. 3.4e38) and would overflow or flush to 0; scale them "
                          "(the best base pose does not depend on their scale), e.g. to sum 1", field=where)  # fmt: skip


def check_planner_dict(top: dict, base: dict, grasp: dict, where: str = "planner") -> None:
    """The per-field rules on plain dictionaries (before the config classes are built, whose
    own checks raise plain ``ValueError`` / ``TypeError``)."""
    _apply(top, _TOP_RULES, where)
    _apply(base, _BASE_RULES, f"{where}.base_pose")
    _apply(grasp, _GRASP_RULES, f"{where}.grasp")
    if "weights" in base:
        _weights(f"{where}.base_pose.weights", base["weights"])


def check_base_pose_config(config: Any, where: str = "planner.base_pose") -> tuple[float, float, float]:
    """Check the ranges of a `joinjax.base_pose.BasePoseConfig` (run by its constructor, so a
    config built by hand is refused as one read from Hydra is); returns its weights, normalised
    to sum 1. ``where`` is the field's path in the Hydra tree (``planner.base_pose``).

    Raises:
        ConfigError: naming the first field out of range.
    """
    _apply(config, _BASE_RULES, where)
    if config.min_depth >= config.max_depth:
        raise ConfigError(f"min_depth ({config.min_depth}) must be below max_depth ({config.max_depth})",
                          field=f"{where}.min_depth")  # fmt: skip
    cam = config.camera
    if not (isinstance(cam, (tuple, list)) and len(cam) == 6):
        raise ConfigError("expected (fx, fy, cx, cy, width, height)", field=f"{where}.camera")
    for i, name in enumerate(("fx", "fy", "cx", "cy")):
        _real(f"{where}.camera[{i}] ({name})", cam[i], lo=0.0, lo_open=name in ("fx", "fy"))
    for i, name in ((4, "width"), (5, "height")):
        _int(f"{where}.camera[{i}] ({name})", cam[i], lo=1)
    return _weights(f"{where}.weights", config.weights)


def check_grasp_config(config: Any, where: str = "planner.grasp") -> None:
    """Check the ranges of a `joinjax.grasp.GraspConfig` (run by its constructor).

    Raises:
        ConfigError: naming the first field out of range.
    """
    _apply(config, _GRASP_RULES, where)
    for name in ("virtual_limits", "rollout_virtual_limits"):
        for i, limits in enumerate(getattr(config, name) or ()):
            for j, v in enumerate(limits):
                _real(f"{where}.{name}[{i}][{j}]", v)
    for i, v in enumerate(config.arm_check_lifts):
        _real(f"{where}.arm_check_lifts[{i}]", v, lo=0.0)
    for i, v in enumerate(config.rollout_joint_cost or ()):
        _real(f"{where}.rollout_joint_cost[{i}]", v, lo=0.0, lo_open=True)


def check_planner_config(config: Any, where: str = "planner") -> tuple[float, float, float]:
    """Check every range of a `PlannerConfig`; returns its weights, normalised to sum 1.

    Raises:
        ConfigError: naming the first field out of range.
    """
    _apply(config, _TOP_RULES, where)
    if config.depth_window % 2 == 0:
        raise ConfigError(f"must be odd (a window centred on the pixel), got {config.depth_window}",
                          field=f"{where}.depth_window")  # fmt: skip
    _apply(config.free_space, _FREE_SPACE_RULES, f"{where}.free_space")
    if config.free_space.size > MAX_FREE_SPACE_SIZE:  # the map is size x size cells whatever the resolution
        raise ConfigError(f"must be <= {MAX_FREE_SPACE_SIZE} cells per side ({MAX_FREE_SPACE_SIZE**2:,} cells in all), got "
                          f"{config.free_space.size}: the map is size x size cells (its cell side is coarsened to fit "
                          "the region), so a larger size only costs memory", field=f"{where}.free_space.size")  # fmt: skip
    b, g = config.base_pose, config.grasp
    weights = check_base_pose_config(b, f"{where}.base_pose")
    # the candidate budgets are the planner's (a `BasePosePlanner` / `GraspPlanner` built by hand,
    # as the benchmark's 1e8-candidate grids are, is not held to them)
    n_xy = 2 * b.extent / b.spacing + 1
    n = n_xy * n_xy * b.n_headings
    if not math.isfinite(n) or n > MAX_GRID_CANDIDATES:
        raise ConfigError(
            f"spacing {b.spacing} m over extent {b.extent} m with {b.n_headings} headings gives ~{n:.3g} Phase-2 "
            f"candidates, more than the budget of {MAX_GRID_CANDIDATES:,}; use a larger spacing",
            field=f"{where}.base_pose.spacing",
        )
    check_grasp_config(g, f"{where}.grasp")
    if g.n_directions * g.n_rolls > MAX_GRASP_CANDIDATES:
        raise ConfigError(f"n_directions x n_rolls = {g.n_directions * g.n_rolls} is more than the budget of "
                          f"{MAX_GRASP_CANDIDATES:,} Phase-3 candidates", field=f"{where}.grasp.n_directions")  # fmt: skip
    return weights


def checked_settings(from_dict: Callable[[Any], Any]) -> Callable[[Any], Any]:
    """Wrap a ``from_dict(d)``: the settings' types and ranges are checked on the plain
    dictionaries first (`check_planner_dict`), and any ``TypeError`` / ``ValueError`` the
    config classes raise becomes a `ConfigError`, so a bad setting never escapes untyped."""

    @functools.wraps(from_dict)
    def wrapper(d: Any) -> Any:
        if d is not None and not isinstance(d, dict):
            raise ConfigError(f"expected a mapping of settings, got {type(d).__name__}", field="planner")
        subs = {}
        for name in ("base_pose", "grasp"):
            sub = (d or {}).get(name)
            if sub is not None and not isinstance(sub, dict):
                raise ConfigError(f"expected a mapping of settings, got {type(sub).__name__}", field=f"planner.{name}")
            subs[name] = dict(sub or {})
        top = {k: v for k, v in (d or {}).items() if not isinstance(v, dict)}
        check_planner_dict(top, subs["base_pose"], subs["grasp"])
        try:
            return from_dict(d)
        except JoinError:
            raise
        except (TypeError, ValueError) as err:  # the phase configs' own checks
            raise ConfigError(str(err), field="planner") from None

    return wrapper
