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

from joinjax.robots.description import GripperGeometry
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

#: the grasp centre between the SG3's fingertips: the tool frame (x palm -> fingertips)
TOOL_FRAME = "link_grasp_center"
#: the head's D435i, optical convention (z forward, x right, y down)
CAMERA_FRAME = "camera_color_optical_frame"
#: the wrist-yaw link: the p_ee of S_o,ee (Phase 2)
WRIST_FRAME = "link_wrist_yaw"
#: Phase 2's reach IK: the grasp centre onto p* over lift, telescope and wrist yaw (wrist
#: pitch / roll at 0, base fixed)
REACH_JOINTS = ("joint_lift", "joint_arm", "joint_wrist_yaw")
#: collision geoms (boxes) by role: the base, mast and head (what turns with the base), the
#: arm at the reach configuration (lift to wrist yaw; Phase 3 checks the gripper itself), and
#: Phase 3's arm at q* (every geom but the gripper's and the footprint's: the lift, arm and
#: wrist, the wrist pitch / roll links too; tests/reference checks it against the MJCF's lift
#: subtree)
FOOTPRINT_GEOMS = ("col_base", "col_laser", "col_mast", "col_head", "col_head_pan", "col_head_tilt")
ARM_GEOMS = ("col_lift", "col_arm_outer", "col_arm_inner", "col_arm_l0", "col_wrist_yaw", "col_wrist_yaw_bottom")
GRASP_ARM_GEOMS = (*ARM_GEOMS, "col_wrist_pitch", "col_wrist_roll")
GRIPPER_GEOMS = ("col_gripper", "col_finger_left", "col_finger_right")
#: finger joints of the URDF (joint_gripper_finger_left / _right origins) in link_grasp_center
#: coordinates: the pivots the fingers open about, axes along the grasp frame's z (the MJCF
#: freezes the fingers, so these come from the URDF; tests/test_grasp.py checks them there).
FINGER_PIVOTS = np.array([[-0.192809, 0.024503, 0.0], [-0.192809, -0.024693, 0.0]])
#: the SG3 (palm box, left / right finger boxes) for Phase 3's collision model
GRIPPER = GripperGeometry(
    kind="parallel",
    frame=TOOL_FRAME,
    palm=GRIPPER_GEOMS[:1],
    fingers=GRIPPER_GEOMS[1:],
    finger_pivots=FINGER_PIVOTS,
    pivot_axis=(0.0, 0.0, 1.0),
)
#: the head geoms the camera sits inside (never rendered by the scene's depth camera)
HEAD_GEOMS = ("col_head", "col_head_pan", "col_head_tilt")
COLLISION_GEOMS = {"footprint": FOOTPRINT_GEOMS, "arm": ARM_GEOMS, "grasp_arm": GRASP_ARM_GEOMS,
                   "gripper": GRIPPER_GEOMS, "head": HEAD_GEOMS}  # fmt: skip
#: the lift: the arm comes down on it onto the pre-grasp from the travel height (Phase 3's arm filter)
LIFT_JOINT = "joint_lift"
#: Phase 3's virtual base joint: the base translating along its heading within +-0.3 m, as
#: Stretch's own IK does with its virtual ``joint_mobile_base_translation``
VIRTUAL_JOINTS = ("base_x",)
VIRTUAL_LIMITS = ((-0.3, 0.3),)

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


@dataclass(frozen=True)
class ClosedFormReach:
    """Phase 2's optional seed hook of the Stretch (`RobotSpec.reach_seed`): `reach_seed` over
    `REACH_JOINTS` and `look_at_seed` over the head, from the robot's `ReachGeometry`."""

    geom: ReachGeometry

    def reach(self, p_base_target, lower, upper):
        return reach_seed(self.geom, p_base_target, lower, upper)

    def look_at(self, p_base_target):
        return look_at_seed(self.geom, p_base_target)


def yaw_offsets(n_seeds: int) -> np.ndarray:
    """0, +pi/4, -pi/4, +pi/2, -pi/2, ...: wrist-yaw offsets of the seeds from the analytic one."""
    k = np.arange(1, n_seeds)
    return np.concatenate([[0.0], np.where(k % 2 == 1, 1.0, -1.0) * ((k + 1) // 2) * (np.pi / 4)])


@dataclass(frozen=True)
class WristGraspSeed:
    """Phase 3's optional seed hook of the Stretch (`RobotSpec.grasp_seed`): the wrist's closed form.

    The Stretch's wrist gives the approach axis a = (sin y cos p, -cos y cos p, sin p) at wrist
    yaw y and pitch p (roll turns about a), so y = atan2(a_x, -a_y) (moved into the yaw range
    by 2 pi where possible), p = asin(a_z), and with `rotation_from_approach_roll`'s convention
    the roll is phi (wrapped into (-pi, pi]). Lift, arm and the base translation are pure
    translations (base z, -y, x), so one FK at those wrist angles gives them exactly:
    (x, -arm, lift) += p* - p_grasp. Seed 0 is this analytic solution (exact up to clipping and
    the URDF's micro-offsets); seed s > 0 offsets the wrist yaw by `yaw_offsets`. With the
    default virtual joint the pose fixes q* uniquely (one wrist branch fits the pitch range), so
    the seeds agree (tests/test_grasp.py); they matter with redundant virtual joints.
    """

    x_idx: int
    lift_idx: int
    arm_idx: int
    yaw_idx: int
    pitch_idx: int
    roll_idx: int

    @staticmethod
    def of(robot) -> "WristGraspSeed":
        i = robot.joint_index
        return WristGraspSeed(i("base_x"), i("joint_lift"), i("joint_arm"), i("joint_wrist_yaw"),
                              i("joint_wrist_pitch"), i("joint_wrist_roll"))  # fmt: skip

    def seeds(self, robot, q_base, a, phi, p_target, lower, upper, n_seeds: int):
        """[n_seeds, nq] seeds of one candidate (pure jnp); ``robot`` is the (traced) robot pytree."""
        import jax
        import jax.numpy as jnp

        dtype = q_base.dtype
        yaw0 = jnp.arctan2(a[0], -a[1])
        yaw0 = jnp.where(yaw0 < lower[self.yaw_idx], yaw0 + 2 * jnp.pi, yaw0)
        pitch0 = jnp.arcsin(jnp.clip(a[2], -1.0, 1.0))
        fk = robot.chain(TOOL_FRAME).fk

        def one(dyaw):
            roll0 = jnp.arctan2(jnp.sin(phi), jnp.cos(phi))  # into (-pi, pi]
            q = q_base.at[self.yaw_idx].set(yaw0 + dyaw).at[self.pitch_idx].set(pitch0).at[self.roll_idx].set(roll0)
            q = q.at[self.lift_idx].set(0.0).at[self.arm_idx].set(0.0)
            q = jnp.clip(q, lower, upper)
            p, _ = fk(q)
            d = p_target - p
            q = q.at[self.lift_idx].add(d[2]).at[self.arm_idx].add(-d[1]).at[self.x_idx].add(d[0])
            return jnp.clip(q, lower, upper)

        return jax.vmap(one)(jnp.asarray(yaw_offsets(n_seeds), dtype))


def host_wrist_seed(kin):
    """The evaluation's host IK seed hook of the Stretch (`RobotSpec.host_ik_seed`): a function
    ``seed(p_target, R_target, q_nominal) -> q`` over ``kin`` (a
    `joinjax.evaluation.kinematics.RobotKinematics` of this robot, numpy), as
    `WristGraspSeed`'s seed 0: wrist yaw / pitch from the approach axis (the frame's x), roll
    from its finger axis, then lift / arm / base_x by one FK (the base at its frame's origin)."""
    import math

    r = kin.robot
    i = {n: r.joint_index(n) for n in BASE_JOINTS + ("joint_lift", "joint_arm", "joint_wrist_yaw", "joint_wrist_pitch", "joint_wrist_roll")}

    def seed(p_target, R_target, q_nominal) -> np.ndarray:
        a, y = R_target[:, 0], R_target[:, 1]
        q = np.asarray(q_nominal, np.float64).copy()
        q[[i["base_x"], i["base_y"], i["base_yaw"]]] = 0.0
        yaw = math.atan2(a[0], -a[1])
        if yaw < kin.lower[i["joint_wrist_yaw"]]:
            yaw += 2 * math.pi
        pitch = math.asin(float(np.clip(a[2], -1.0, 1.0)))
        q[i["joint_wrist_yaw"]], q[i["joint_wrist_pitch"]], q[i["joint_wrist_roll"]] = yaw, pitch, 0.0
        q[i["joint_lift"]], q[i["joint_arm"]] = 0.0, 0.0
        q = np.clip(q, kin.lower, kin.upper)
        _, R0, _ = kin.fk_jacobian(q)
        # roll: the angle about a from the roll-0 finger axis to the target's
        y0 = R0[:, 1]
        q[i["joint_wrist_roll"]] = math.atan2(float(np.cross(y0, y) @ a), float(y0 @ y))
        q = np.clip(q, kin.lower, kin.upper)
        p, _, _ = kin.fk_jacobian(q)
        d = np.asarray(p_target) - p
        q[i["joint_lift"]] += d[2]
        q[i["joint_arm"]] += -d[1]
        q[i["base_x"]] += d[0]
        return q

    return seed


def arm_axis(robot) -> tuple[np.ndarray, np.ndarray]:
    """The baseline's arm axis hook (`RobotSpec.arm_axis`): (o_base, u_base), the grasp centre
    with the arm retracted and the wrist yaw at 0, and the telescope's extension direction, both
    in the base frame (`reach_geometry`: o = c + r0, u = e_arm)."""
    geom = reach_geometry(robot)
    return geom.c + geom.r0, geom.e_arm


SPEC = RobotSpec(
    name=NAME,
    asset="stretch3.xml",
    home=HOME,
    tool_frame=TOOL_FRAME,
    velocity_limit=VELOCITY_LIMIT,
    base_joints=tuple(JOINTS[i] for i in BASE),
    arm_joints=tuple(JOINTS[i] for i in ARM),
    head_joints=tuple(JOINTS[i] for i in HEAD),
    camera_frame=CAMERA_FRAME,
    edit=_edit,
    options=("joint_limits",),
    gripper=GRIPPER,
    collision_geoms=COLLISION_GEOMS,
    reach_joints=REACH_JOINTS,
    wrist_frame=WRIST_FRAME,
    virtual_joints=VIRTUAL_JOINTS,
    virtual_limits=VIRTUAL_LIMITS,
    task_joint_cost=TASK_JOINT_COST,
    stow=STOW,
    grasp_roll_joint="joint_wrist_roll",
    lift_joint=LIFT_JOINT,
    reach_seed=lambda robot: ClosedFormReach(reach_geometry(robot)),
    grasp_seed=lambda robot: WristGraspSeed.of(robot),
    host_ik_seed=host_wrist_seed,
    arm_axis=arm_axis,
)
