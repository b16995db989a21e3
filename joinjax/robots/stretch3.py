"""Hello Robot Stretch 3 (DexWrist 3 + SG3 gripper): the complement (model: assets/robots/stretch3.xml).

The model is generated from the official SE3 URDF of `hello-robot-stretch-urdf` by
scripts/build_robot_mjcf.py. The mobile base is three planar joints (x, y, yaw) on the floor;
the four telescoping arm joints are one joint ``joint_arm`` (their sum, 0-0.52 m).

Joint limits: the URDF's ranges are wider than what Hello Robot's SDK (``stretch_body``) lets the
joints reach (it clips a target silently to its own range). `load_robot("stretch3")` therefore
narrows every joint to the intersection of the URDF range and the SDK's (`planner_limits`): the
robot's own calibration where ``stretch_body`` is importable and its fleet folder is configured
(``HELLO_FLEET_PATH`` / ``HELLO_FLEET_ID``), else the SE3 template's shipped defaults
(`SE3_TEMPLATE_PARAMS`). Narrowed from the URDF by the template: wrist yaw [-1.409, 4.0],
wrist pitch [-1.57, 0.451], wrist roll [-2.911, 2.918], head tilt [-1.53, 0.419] rad.
``load_robot("stretch3", joint_limits="urdf")`` keeps the generated model's (URDF) ranges.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from joinjax.robots.spec import RobotSpec

NAME = "stretch3"
URDF = "SE3/stretch_description_SE3_eoa_wrist_dw3_tool_sg3.urdf"

JOINTS = (
    "base_x", "base_y", "base_yaw",
    "joint_lift", "joint_arm",
    "joint_wrist_yaw", "joint_wrist_pitch", "joint_wrist_roll",
    "joint_head_pan", "joint_head_tilt",
)  # fmt: skip
#: indices into q of the planar base, the manipulator proper, and the head
BASE = (0, 1, 2)
ARM = (3, 4, 5, 6, 7)
HEAD = (8, 9)
#: the joint groups by name (`JOINTS` order): base (planar virtual joints), arm (lift, telescope, wrist), head
BASE_JOINTS = tuple(JOINTS[i] for i in BASE)
ARM_JOINTS = tuple(JOINTS[i] for i in ARM)
HEAD_JOINTS = tuple(JOINTS[i] for i in HEAD)

#: base at the origin, lift mid-height, arm retracted, wrist straight out, head turned to the
#: arm side (-y) and tilted down to see the grasp centre.
HOME = np.array([0.0, 0.0, 0.0, 0.6, 0.1, 0.0, 0.0, 0.0, -1.5708, -0.9])
#: nominal joint speed limits (m/s for base / lift / arm, rad/s otherwise), used for safety caps;
#: conservative round numbers below the hardware maxima, override them per deployment.
VELOCITY_LIMIT = np.array([0.3, 0.3, 1.0, 0.11, 0.14, 1.0, 1.0, 1.0, 1.0, 1.0])

#: relative cost of moving each joint while tracking a task motion (a weighted least-norm
#: resolved rate, dq = W^-1 J^T (J W^-1 J^T + lambda I)^-1 e with W = diag(cost)): the base's
#: translation is expensive and the wrist cheap, as in Hello Robot's own Stretch IK, so a task
#: motion moves the base only where the arm cannot. Keys: the base's forward translation
#: (``base_x`` of the base frame, the virtual joint of Phase 3) and the arm joints.
TASK_JOINT_COST = {"base_x": 10.0, "joint_lift": 1.0, "joint_arm": 1.0,
                   "joint_wrist_yaw": 0.5, "joint_wrist_pitch": 0.5, "joint_wrist_roll": 0.5}  # fmt: skip

#: arm joints for looking: retracted, wrist folded back (yaw ~3.4 rad, pitch / roll 0) so the
#: gripper is out of the head camera's view of the workspace.
STOW = {"joint_arm": 0.0, "joint_wrist_yaw": 3.4, "joint_wrist_pitch": 0.0, "joint_wrist_roll": 0.0}


def stowed(q, joint_names=JOINTS):
    """``q`` with the arm stowed (`STOW`); base, lift and head untouched (numpy, one q)."""
    q = np.array(q, dtype=np.float64)
    for name, value in STOW.items():
        q[joint_names.index(name)] = value
    return q


# ----------------------------------------------------------------------------- stretch_body limits
#: joinjax joint -> stretch_body device (its key in the SDK's robot params)
SDK_DEVICES = {
    "joint_lift": "lift", "joint_arm": "arm",
    "joint_wrist_yaw": "wrist_yaw", "joint_wrist_pitch": "wrist_pitch", "joint_wrist_roll": "wrist_roll",
    "joint_head_pan": "head_pan", "joint_head_tilt": "head_tilt",
}  # fmt: skip
#: The parameters of stretch_body 0.7.31's SE3 template (``stretch_body/robot_params_SE3.py``:
#: ``configuration_params_template``, the ``SE3_*_DW3`` / ``SE3_stretch_gripper_SG3`` device
#: params and the nominal head params) that fix the joint ranges and the gripper's pct scale.
#: ``range_m`` (m) bounds the steppers; a Dynamixel's range is ``range_t`` (encoder ticks) read
#: through ``zero_t``, ``gr`` and ``flip_encoder_polarity`` (`dynamixel_ticks_to_rad`). The head's
#: and the wrist yaw's / gripper's ``range_t`` / ``zero_t`` are per-robot calibration: a real
#: robot's fleet folder overrides them (`read_sdk_params`).
SE3_TEMPLATE_PARAMS = {
    "lift": {"range_m": [0.0, 1.1]},
    "arm": {"range_m": [0.0, 0.52]},
    "wrist_yaw": {"range_t": [0, 9340], "zero_t": 7136, "gr": 2.4, "flip_encoder_polarity": 1},
    "wrist_pitch": {"range_t": [730, 2048], "zero_t": 1024, "gr": 1.0, "flip_encoder_polarity": 1},
    "wrist_roll": {"range_t": [150, 3950], "zero_t": 2048, "gr": 1.0, "flip_encoder_polarity": 0},
    "head_pan": {"range_t": [0, 3827], "zero_t": 1250, "gr": 1.0, "flip_encoder_polarity": 1},
    "head_tilt": {"range_t": [1775, 3150], "zero_t": 2048, "gr": 1.0, "flip_encoder_polarity": 1},
    "stretch_gripper": {
        "range_t": [0, 9102], "zero_t": 3279, "gr": 1.0, "flip_encoder_polarity": 0,
        "gripper_conversion": {
            "finger_length_m": 0.171, "open_aperture_m": 0.09, "closed_aperture_m": 0.0,
            "open_robotis": 70.0, "closed_robotis": 0.0,
        },
    },
}  # fmt: skip
JOINT_LIMIT_SOURCES = ("sdk", "template", "urdf")


def dynamixel_ticks_to_rad(ticks: float, device: Mapping) -> float:
    """A Dynamixel joint's angle (rad) at encoder ``ticks``, as stretch_body converts it:

        theta = s (ticks - zero_t) (2 pi / 4096) / gr,    s = -1 if flip_encoder_polarity else +1
    """
    sign = -1.0 if device["flip_encoder_polarity"] else 1.0
    return sign * (float(ticks) - float(device["zero_t"])) * (2.0 * math.pi / 4096.0) / float(device["gr"])


def sdk_joint_limits(params: Mapping) -> dict[str, tuple[float, float]]:
    """The SDK's hard range ``{joint: (lower, upper)}`` (m or rad) of the seven limited joints,
    from a stretch_body robot-params dict (`SE3_TEMPLATE_PARAMS` or a robot's own, the shape of
    ``RobotParams.get_params()[1]``): ``range_m`` for lift and arm, `dynamixel_ticks_to_rad` of
    both ends of ``range_t`` (sorted) for the wrist and head joints."""
    out = {}
    for joint, device in SDK_DEVICES.items():
        if device not in params:
            raise KeyError(f"stretch_body params have no {device!r} entry (joint {joint}); keys: {sorted(params)}")
        p = params[device]
        if "range_m" in p:
            lo, hi = (float(v) for v in p["range_m"])
        else:
            lo, hi = sorted(dynamixel_ticks_to_rad(t, p) for t in p["range_t"])
        out[joint] = (lo, hi)
    return out


def read_sdk_params() -> dict | None:
    """This robot's stretch_body params (``RobotParams.get_params()[1]``: template, fleet
    configuration and user YAML merged), or ``None`` where stretch_body is not importable or no
    fleet folder is configured (``HELLO_FLEET_PATH`` / ``HELLO_FLEET_ID`` with the two YAML files;
    stretch_body itself exits the process when they are missing, hence the check first)."""
    path, fleet = os.environ.get("HELLO_FLEET_PATH"), os.environ.get("HELLO_FLEET_ID")
    if not path or not fleet:
        return None
    folder = os.path.join(path, fleet)
    if not all(os.path.isfile(os.path.join(folder, f)) for f in ("stretch_user_params.yaml", "stretch_configuration_params.yaml")):
        return None
    try:
        from stretch_body.robot_params import RobotParams
    except (ImportError, SystemExit):
        return None
    return RobotParams.get_params()[1]


def planner_limits(model_limits: Mapping[str, tuple[float, float]], sdk_limits: Mapping[str, tuple[float, float]]):
    """Per joint the intersection [max(lo_model, lo_sdk), min(hi_model, hi_sdk)]: ranges the
    model's geometry allows AND the SDK will reach. An empty intersection is a `ValueError`."""
    out = dict(model_limits)
    for joint, (lo_s, hi_s) in sdk_limits.items():
        lo_m, hi_m = model_limits[joint]
        lo, hi = max(lo_m, lo_s), min(hi_m, hi_s)
        if not lo < hi:
            raise ValueError(f"{joint}: the model range [{lo_m}, {hi_m}] and the SDK's [{lo_s}, {hi_s}] do not overlap")
        out[joint] = (lo, hi)
    return out


def _sdk_limits(joint_limits: str) -> dict[str, tuple[float, float]] | None:
    """The SDK ranges of the ``joint_limits`` source (``None`` for ``"urdf"``)."""
    if joint_limits not in JOINT_LIMIT_SOURCES:
        raise ValueError(f"joint_limits must be one of {JOINT_LIMIT_SOURCES}, got {joint_limits!r}")
    if joint_limits == "urdf":
        return None
    params = read_sdk_params() if joint_limits == "sdk" else None
    return sdk_joint_limits(params if params is not None else SE3_TEMPLATE_PARAMS)


def narrow_limits(joint_names, lower, upper, *, joint_limits: str = "sdk") -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` arrays (in ``joint_names`` order) narrowed to `planner_limits`, the way
    `load_robot` narrows the model: for consumers that read the MJCF themselves (the Pinocchio
    reference), so that every model of the Stretch has the same ranges."""
    lower, upper = np.array(lower, np.float64), np.array(upper, np.float64)
    sdk = _sdk_limits(joint_limits)
    if sdk is None:
        return lower, upper
    names = list(joint_names)
    model = {j: (float(lower[names.index(j)]), float(upper[names.index(j)])) for j in sdk}
    for joint, (lo, hi) in planner_limits(model, sdk).items():
        lower[names.index(joint)], upper[names.index(joint)] = lo, hi
    return lower, upper


def _edit(spec, *, joint_limits: str = "sdk", **unknown) -> None:
    """Narrow the MjSpec's joint ranges to `planner_limits` (before compile).

    ``joint_limits``: ``"sdk"`` (this robot's stretch_body params where available, else the SE3
    template), ``"template"`` (`SE3_TEMPLATE_PARAMS`), ``"urdf"`` (the generated model as is).
    """
    if unknown:
        raise TypeError(
            f"robot {NAME!r} has no load options other than joint_limits ({' | '.join(JOINT_LIMIT_SOURCES)}); "
            f"got {sorted(unknown)}"
        )
    sdk = _sdk_limits(joint_limits)
    if sdk is None:
        return
    model = {j: tuple(float(v) for v in spec.joint(j).range) for j in sdk}
    for joint, (lo, hi) in planner_limits(model, sdk).items():
        spec.joint(joint).range = [lo, hi]


SPEC = RobotSpec(
    name=NAME,
    asset="stretch3.xml",
    home=HOME,
    tool_frame="link_grasp_center",
    velocity_limit=VELOCITY_LIMIT,
    base_joints=tuple(JOINTS[i] for i in BASE),
    arm_joints=tuple(JOINTS[i] for i in ARM),
    head_joints=tuple(JOINTS[i] for i in HEAD),
    camera_frame="camera_color_optical_frame",
    edit=_edit,
)


# ----------------------------------------------------------------------------- closed-form seeds
@dataclass(frozen=True)
class ReachGeometry:
    """The Stretch's grasp-centre reach in its base frame, with wrist pitch = roll = 0:

        p(lift, arm, yaw) = c + lift e_lift + arm e_arm + cos(yaw) r0 + sin(yaw) r90

    exact for our model (prismatic lift and arm, yaw a rotation of the offset r about its
    axis); read off the model by FK at setup (`reach_geometry`), so it follows the MJCF.
    Also the head: pan / tilt pivot ``p_head`` and the camera's look direction at pan = tilt = 0.
    """

    c: np.ndarray
    e_lift: np.ndarray
    e_arm: np.ndarray
    r0: np.ndarray
    r90: np.ndarray
    p_head: np.ndarray


def reach_geometry(robot) -> ReachGeometry:
    """Fit `ReachGeometry` from a handful of FK evaluations (float64, numpy)."""
    i_lift, i_arm, i_yaw = (robot.joint_index(j) for j in ("joint_lift", "joint_arm", "joint_wrist_yaw"))
    q = np.zeros(robot.nq)

    def p(lift=0.0, arm=0.0, yaw=0.0):
        x = q.copy()
        x[[i_lift, i_arm, i_yaw]] = lift, arm, yaw
        return np.asarray(robot.chain("link_grasp_center").fk(np.asarray(x))[0], np.float64)

    import jax

    with jax.enable_x64(True):  # fit in float64 whatever the caller's precision
        p0 = p()
        c = 0.5 * (p0 + p(yaw=np.pi))
        geom = ReachGeometry(
            c=c, e_lift=p(lift=1.0) - p0, e_arm=(p(arm=0.5) - p0) / 0.5, r0=p0 - c, r90=p(yaw=np.pi / 2) - c,
            p_head=np.asarray(robot.chain("link_head_tilt").fk(np.asarray(q))[0], np.float64),
        )  # fmt: skip
    return geom


def reach_seed(geom: ReachGeometry, p_base_target, lower, upper):
    """Closed-form (lift, arm, yaw) putting the grasp centre on ``p_base_target`` (base frame).

    Along m = n x e_arm (n the yaw axis) only the yaw term moves:  A cos(yaw) + B sin(yaw) = C,
    so yaw = atan2(B, A) +- acos(C / hypot(A, B)); then lift and arm by least squares on the rest.
    Of the two branches (each wrapped by 2 pi into the yaw range) the one closest to the joint
    limits is kept. Unreachable targets get the nearest yaw; the IK polish then fails them.
    ``lower`` / ``upper`` are the (lift, arm, yaw) limits. Pure jnp, one target.
    """
    import jax.numpy as jnp

    n = np.cross(geom.r0, geom.r90)
    n = n / np.linalg.norm(n)
    m = np.cross(n, geom.e_arm)
    m = m / np.linalg.norm(m)
    A, B = float(geom.r0 @ m), float(geom.r90 @ m)
    E = np.stack([geom.e_lift, geom.e_arm], axis=1)  # [3, 2]
    E_pinv = np.linalg.pinv(E)
    dtype = p_base_target.dtype
    w = p_base_target - jnp.asarray(geom.c, dtype)
    C = w @ jnp.asarray(m, dtype)
    phi = np.arctan2(B, A)
    half = jnp.arccos(jnp.clip(C / np.hypot(A, B), -1.0, 1.0))
    lower, upper = jnp.asarray(lower, dtype), jnp.asarray(upper, dtype)

    def branch(yaw):
        yaw = jnp.where(yaw < lower[2], yaw + 2 * jnp.pi, yaw)
        yaw = jnp.where(yaw > upper[2], yaw - 2 * jnp.pi, yaw)
        rest = w - jnp.cos(yaw) * jnp.asarray(geom.r0, dtype) - jnp.sin(yaw) * jnp.asarray(geom.r90, dtype)
        lift, arm = jnp.asarray(E_pinv, dtype) @ rest
        x = jnp.stack([lift, arm, yaw])
        violation = jnp.sum(jnp.maximum(lower - x, 0.0) + jnp.maximum(x - upper, 0.0))
        return x, violation

    x1, v1 = branch(phi + half)
    x2, v2 = branch(phi - half)
    return jnp.clip(jnp.where(v1 <= v2, x1, x2), lower, upper)


def look_at_seed(geom: ReachGeometry, p_base_target):
    """Closed-form (pan, tilt) pointing the head toward ``p_base_target`` from the tilt pivot
    (the camera sits a few cm off the axes; a Gauss-Newton step or two finishes the job)."""
    import jax.numpy as jnp

    d = p_base_target - jnp.asarray(geom.p_head, p_base_target.dtype)
    pan = jnp.arctan2(d[1], d[0])
    tilt = jnp.arctan2(d[2], jnp.sqrt(d[0] ** 2 + d[1] ** 2 + 1e-12))
    return pan, tilt
