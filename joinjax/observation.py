"""`Observation`: what the robots (or a simulated scene) hand to the planner at one moment.

The same type comes from `joinjax.scene.World.observe` in simulation and from the robot
adapters on hardware, so everything downstream of it runs one code path:

* the anchor's state: ``q_anchor[n_anchor]`` (its joints: the Gen3's 7, the JACO2's 6) and
  ``T_world_anchor_base[4, 4]`` (the anchor base frame A: +x forward along the wheelchair, +z up);
* the complement's state: ``q_complement[n_complement]`` in its ``joint_names`` order (the
  Stretch's 10 of `joinjax.robots.stretch3.JOINTS`, TIAGo's 13), the planar base (x, y, yaw)
  first, in the world frame (a yaw outside [-pi, pi] is wrapped into it); the planner checks
  both lengths against its robots;
* the head camera frame: ``rgb[H, W, 3]`` uint8, ``depth[H, W]`` float32 z-depth in metres
  (0 or non-finite = no depth), registered to ``rgb``; ``intrinsics``; ``T_world_cam[4, 4]``
  (pose of ``camera_color_optical_frame``, OpenCV axes: x right, y down, z forward);
* ``task``: the task text tau.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from joinjax.camera import CameraError, Intrinsics, check_depth_image, check_rigid
from joinjax.errors import ShapeError
from joinjax.untrusted import InputError, short_repr

__all__ = ["MAX_WORLD_COORD", "Observation"]

#: bound (m) on every position in an observation (frame translations, the planar base x, y): a
#: room is a few metres; 1e39 m overflows the planner's float32 and 1e6 m leaves no precision
MAX_WORLD_COORD = 1.0e4


@dataclasses.dataclass(frozen=True, eq=False)
class Observation:
    """One observation; arrays are checked (shape, dtype) and converted on construction."""

    q_anchor: np.ndarray
    T_world_anchor_base: np.ndarray
    q_complement: np.ndarray
    rgb: np.ndarray
    depth: np.ndarray
    intrinsics: Intrinsics
    T_world_cam: np.ndarray
    task: str

    def __post_init__(self) -> None:
        def as_float(name: str, shape: tuple[int, ...] | int) -> None:
            try:
                raw = np.asarray(getattr(self, name))
            except (TypeError, ValueError, OverflowError):  # ragged rows, an integer beyond any dtype
                raw = None
            if raw is not None and raw.dtype.kind == "c":  # float64 would drop the imaginary part silently
                raise InputError(f"Observation.{name} must be real numbers, got a complex array", field=name)
            # only integers and floats are numbers here: float64 would parse text ("0.1", b"1"),
            # turn bools into 0 / 1 rad and call objects' __float__
            if raw is None or raw.dtype.kind not in "iuf":
                got = f"a {raw.dtype} array" if raw is not None and raw.dtype.kind != "O" else short_repr(getattr(self, name), 80)
                raise InputError(f"Observation.{name} must be an array of numbers (int or float; not text, bools or "
                                 f"objects), got {got}", field=name)  # fmt: skip
            a = raw.astype(np.float64, copy=False)
            if isinstance(shape, int):  # a joint vector of at least this many values (its robot's nq)
                if a.ndim != 1 or a.shape[0] < shape:
                    raise ShapeError(f"Observation.{name} must be a joint vector of at least {shape} values, got shape {a.shape}")
            elif a.shape != shape:
                raise ShapeError(f"Observation.{name} must have shape {shape}, got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise InputError(f"Observation.{name} has non-finite values", field=name)
            object.__setattr__(self, name, a)

        as_float("q_anchor", 1)
        as_float("T_world_anchor_base", (4, 4))
        as_float("q_complement", 3)  # the planar base first
        object.__setattr__(self, "q_complement", _wrapped_base_yaw(self.q_complement))
        as_float("T_world_cam", (4, 4))
        for name in ("T_world_anchor_base", "T_world_cam"):  # scaled / reflected / sheared poses distort p*
            check_rigid(getattr(self, name), f"Observation.{name}")
        for name, t in (("T_world_anchor_base", self.T_world_anchor_base[:3, 3]), ("T_world_cam", self.T_world_cam[:3, 3]),
                        ("q_complement", self.q_complement[:2])):  # fmt: skip
            if np.max(np.abs(t)) > MAX_WORLD_COORD:
                raise InputError(f"Observation.{name} puts a frame {np.max(np.abs(t)):.3g} m from the world origin, more "
                                 f"than the bound of {MAX_WORLD_COORD:g} m (the planner computes in float32); express "
                                 "the poses in a world frame near the robots", field=name)  # fmt: skip
        if not isinstance(self.intrinsics, Intrinsics):
            raise InputError(f"Observation.intrinsics must be a joinjax.camera.Intrinsics (e.g. Intrinsics.from_matrix(K, "
                             f"width, height)), got {type(self.intrinsics).__name__}", field="intrinsics")  # fmt: skip
        _check_intrinsic_values(self.intrinsics)
        H, W = self.intrinsics.height, self.intrinsics.width
        rgb = np.asarray(self.rgb)
        if rgb.shape != (H, W, 3) or rgb.dtype != np.uint8:
            raise ShapeError(
                f"Observation.rgb must be a [{H}, {W}, 3] uint8 image (the intrinsics' size), "
                f"got {rgb.shape} {rgb.dtype}"
            )
        depth = check_depth_image(self.depth, "Observation.depth")  # float metres, not uint16 mm
        if depth.shape != (H, W):
            raise ShapeError(f"Observation.depth must have shape ({H}, {W}), got {depth.shape}")
        object.__setattr__(self, "rgb", rgb)
        object.__setattr__(self, "depth", depth)
        if not isinstance(self.task, str) or not self.task.strip():
            raise InputError("Observation.task must be a non-empty string", field="task")

    @property
    def image_size(self) -> tuple[int, int]:
        """(width, height) of the images."""
        return self.intrinsics.width, self.intrinsics.height

    @property
    def T_world_base(self) -> np.ndarray:
        """World pose of the complement's base, from ``q_complement[:3]``."""
        import jax

        from joinjax.geometry import T_world_base_from_pose

        with jax.enable_x64(True):
            return np.asarray(T_world_base_from_pose(self.q_complement[:3]), np.float64)


def _wrapped_base_yaw(q: np.ndarray) -> np.ndarray:
    """``q`` with its base yaw ``q[2]`` wrapped to [-pi, pi] when it lies outside (the planner
    computes in float32, where a yaw of 1e7 rad has a spacing of 1 rad); ``atan2(sin, cos)`` in
    float64 reduces the angle against pi itself, not a rounded 2 pi. A yaw already in range, and
    the caller's array, are left untouched."""
    if abs(q[2]) <= np.pi:
        return q
    q = q.copy()
    q[2] = np.arctan2(np.sin(q[2]), np.cos(q[2]))
    return q


def _check_intrinsic_values(K: Intrinsics) -> None:
    """`Intrinsics`' own range checks on its values even where they are jax arrays (which it does
    not check: jax rebuilds it with any leaves); tracers and arrays of several values are refused."""
    values = []
    for name in ("fx", "fy", "cx", "cy"):
        try:
            values.append(np.asarray(getattr(K, name), dtype=np.float64).item())
        except Exception:  # noqa: BLE001 - a tracer, an array of several values
            raise InputError(f"Observation.intrinsics.{name} must be one concrete number of pixels, got "
                             f"{short_repr(getattr(K, name), 60)}", field="intrinsics") from None  # fmt: skip
    try:
        Intrinsics(*values, K.width, K.height)
    except CameraError as err:
        raise InputError(f"Observation.intrinsics: {err}", field="intrinsics") from None
