#!/usr/bin/env python
"""Generate assets/robots/<robot>.xml (MJCF) from a robot's official URDF, one recipe per robot.

    python scripts/build_robot_mjcf.py stretch3            # rewrite assets/robots/stretch3.xml
    python scripts/build_robot_mjcf.py jaco2 tiago         # several robots
    python scripts/build_robot_mjcf.py --all               # every robot of RECIPES
    python scripts/build_robot_mjcf.py tiago OUT.xml       # write elsewhere (the tests regenerate this way)

Every fact that differs between robots is data in `RECIPES` (a `Recipe` per robot): the pip
distribution and the URDF inside it, the root link, the joints kept (in qpos order) and the
movable URDF joints frozen at 0, whether the base gets three planar joints, telescoping chains
merged into one slide, the frames written as sites, the collision boxes (which URDF links each
encloses), the contact bitmasks and the header's description. URDFs:

* stretch3: `hello-robot-stretch-urdf`, stretch_urdf/SE3/stretch_description_SE3_eoa_wrist_dw3_tool_sg3.urdf
* jaco2:    `example-robot-data`, robots/kinova_description/robots/kinova.urdf (Kinova JACO2 j2s6s200)
* tiago:    `example-robot-data`, robots/tiago_description/robots/tiago.urdf (PAL TIAGo, Hey5 hand)

(`example-robot-data` files live under cmeel.prefix/share/example-robot-data/ of the install.)

What the generator does (all float64, deterministic; the output depends only on the URDF file
and its meshes):

* Walks the URDF tree from the recipe's root link, folding fixed joints (and the joints the
  recipe freezes, at 0) into the current body and opening a new MuJoCo body at each kept joint.
  A body's pos/quat is the composition of the URDF fixed transforms up to and including that
  joint's <origin>; the joint sits at the body origin with the URDF axis, so MuJoCo's body frame
  equals the URDF child-link frame. A movable joint neither kept nor frozen is an error.
  Continuous joints that are kept become unlimited hinges; revolute / prismatic ones keep the
  URDF limits. Sibling bodies are ordered so that the qpos order is the recipe's.
* With ``planar_base``, replaces the floating base by three planar joints base_x, base_y (slides)
  and base_yaw (hinge) on the root link, whose frame is the URDF root frame (z = 0 on the floor).
* Merges a telescoping chain of prismatic joints (the Stretch's joint_arm_l3..l0) into one slide
  whose value is their sum: with each URDF joint at q/n the pose of the last link in the first's
  parent is exactly  R = R_1 ... R_n (constant),  p(q) = p(0) + q v,  v = (R_1 a_1 + R_1R_2 a_2 +
  ... + R_1...R_n a_n) / n, so the joint axis (in the last link's frame) is R^T v.
* Writes a site at every frame listed in the recipe's sites at its exact URDF pose (quaternions
  with full repr precision), and each of the recipe's ``offset_sites`` (a point that is no URDF
  frame, e.g. TIAGo's grasp_center) at a fixed offset in a URDF frame, with that frame's
  orientation.
* Fits one box per geom of the recipe around the URDF collision geometry (meshes loaded with
  trimesh, <box>/<sphere>/<cylinder> primitives as their bounding corners) transformed into the
  body frame: the axis-aligned box of the vertices in whichever candidate frame (the body frame
  or a source link's frame) gives the smallest volume. A link named ``link#k`` contributes only
  its k-th <collision> element. The Stretch's telescoping arm is covered by a fixed outer box
  (col_arm_outer, the l4 tube, reaching forward to the retracted inner tubes' front) and a
  moving inner box (col_arm_inner, the l3..l1 tubes, reaching back far enough to meet the outer
  box at full extension), see _arm_boxes. Each box's density gives it its links' URDF mass.
"""

from __future__ import annotations

import fnmatch
import hashlib
import importlib.metadata
import math
import os
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ASSETS = os.path.join(REPO, "assets", "robots")
PLANAR_BASE_JOINTS = ("base_x", "base_y", "base_yaw")


@dataclass(frozen=True)
class Telescope:
    """A chain of prismatic URDF joints merged into one slide ``joint`` (their sum), with the
    Stretch's outer / inner arm boxes (`_arm_boxes`)."""

    joint: str
    chain: tuple[str, ...]
    outer_tube: str  # link the chain starts from (its box is fixed)
    inner_tubes: tuple[str, ...]  # links covered by the moving inner box
    outer_geom: str
    inner_geom: str


@dataclass(frozen=True)
class Recipe:
    """Everything the generator needs to know about one robot (see the module docstring)."""

    name: str
    distribution: str  # pip distribution holding the URDF
    urdf: str  # the URDF's path inside the distribution's install (importlib.metadata files)
    root: str  # URDF root link = the MJCF root body
    qpos_order: tuple[str, ...]  # MuJoCo joints in qpos order (planar base joints included)
    freeze: tuple[str, ...]  # fnmatch patterns of movable URDF joints frozen at 0
    sites: tuple[str, ...]
    geoms: tuple[tuple[str, tuple[str, ...] | None], ...]  # name -> URDF links (None: telescope boxes)
    header: str  # the XML comment, str.format'ed with the fields of `_header_fields`
    planar_base: bool = False
    telescope: Telescope | None = None
    contype: int = 2
    conaffinity: int = 1
    group: int = 3
    #: sites that are no URDF frame: (name, URDF frame, offset [3] in that frame), written at
    #: the frame's pose translated by the offset (the frame's orientation); e.g. TIAGo's
    #: grasp_center, where the object sits in the closing Hey5 (see `TIAGO`)
    offset_sites: tuple[tuple[str, str, tuple[float, float, float]], ...] = ()
    extra: dict = field(default_factory=dict)


# ----------------------------------------------------------------------------- recipes

_STRETCH_HEADER = """<!--
  Hello Robot Stretch 3 (DexWrist 3 + SG3 gripper) for joinjax.
  GENERATED FILE, do not edit: written by scripts/build_robot_mjcf.py from the official URDF
    {distribution} {version}: {urdf}
    sha256 {sha}
  Regenerate (from the repository root, with that package installed):
    python scripts/build_robot_mjcf.py {name}

  Joints (qpos order): {joints}
    base_x, base_y, base_yaw: the planar base (slides along world x, y; hinge about world z),
      unlimited; base_link's frame is the URDF base_link frame (z = 0 on the floor).
    joint_arm = joint_arm_l3 + l2 + l1 + l0 (each 0..0.13 in the URDF); exact when each is q/4.
    Every body frame is the URDF frame of the link it is named after; qpos0 = 0.
    Frozen at 0: the wheels (continuous) and the gripper fingers (URDF limits 0..0).
  Facts: the lift moves link_lift along base_link +z; the arm extends link_arm_l0 along
    base_link -y (axis in the link_arm_l0 frame: {telescope_axis}).
  Sites: the URDF frames of the same names, exact (checked against Pinocchio in
    tests/robots/test_stretch3_model.py).
  Collision geometry (class {name}_collision, group 3): boxes fitted to the URDF collision
    geometry, contype 2 / conaffinity 1 (collides with default world geoms, never with itself).
    The telescoping arm is col_arm_outer (fixed on the lift: the l4 tube, reaching forward to the
    retracted inner tubes) plus col_arm_inner (on link_arm_l0: the l3..l1 tubes' cross-section,
    reaching back to meet col_arm_outer at full extension), so with the arm retracted
    col_arm_inner sticks out behind the l4 tube; col_arm_l0 is the wrist end of the arm.
    Densities give each box its URDF link masses (inertias are the boxes', approximate).
  Quaternions are (w, x, y, z).
-->
"""

STRETCH3 = Recipe(
    name="stretch3",
    distribution="hello-robot-stretch-urdf",
    urdf="stretch_urdf/SE3/stretch_description_SE3_eoa_wrist_dw3_tool_sg3.urdf",
    root="base_link",
    planar_base=True,
    qpos_order=(
        "base_x", "base_y", "base_yaw",
        "joint_lift", "joint_arm",
        "joint_wrist_yaw", "joint_wrist_pitch", "joint_wrist_roll",
        "joint_head_pan", "joint_head_tilt",
    ),  # fmt: skip
    freeze=("joint_right_wheel", "joint_left_wheel", "joint_gripper_finger_right", "joint_gripper_finger_left"),
    telescope=Telescope(
        joint="joint_arm",
        chain=("joint_arm_l3", "joint_arm_l2", "joint_arm_l1", "joint_arm_l0"),
        outer_tube="link_arm_l4",
        inner_tubes=("link_arm_l3", "link_arm_l2", "link_arm_l1"),
        outer_geom="col_arm_outer",
        inner_geom="col_arm_inner",
    ),
    sites=(
        "base_link", "link_mast", "link_lift", "link_arm_l4", "link_arm_l0",
        "link_wrist_yaw", "link_wrist_pitch", "link_wrist_roll", "link_gripper_s3_body",
        "link_grasp_center", "link_gripper_fingertip_left", "link_gripper_fingertip_right",
        "link_head_pan", "link_head_tilt",
        "camera_color_optical_frame", "camera_depth_optical_frame", "gripper_camera_color_optical_frame",
    ),  # fmt: skip
    geoms=(
        ("col_base", ("base_link", "link_left_wheel", "link_right_wheel", "caster_link")),
        ("col_laser", ("laser",)),
        ("col_mast", ("link_mast",)),
        ("col_head", ("link_head",)),
        ("col_lift", ("link_lift",)),
        ("col_arm_outer", None),
        ("col_arm_inner", None),
        ("col_arm_l0", ("link_arm_l0",)),
        ("col_wrist_yaw", ("link_wrist_yaw",)),
        ("col_wrist_yaw_bottom", ("link_wrist_yaw_bottom",)),
        ("col_wrist_pitch", ("link_wrist_pitch",)),
        ("col_wrist_roll", ("link_wrist_roll",)),
        ("col_gripper", ("link_gripper_s3_body", "gripper_camera_link")),
        ("col_finger_left", ("link_gripper_finger_left", "link_gripper_fingertip_left")),
        ("col_finger_right", ("link_gripper_finger_right", "link_gripper_fingertip_right")),
        ("col_head_pan", ("link_head_pan",)),
        ("col_head_tilt", ("link_head_tilt", "camera_link", "link_head_nav_cam")),
    ),
    header=_STRETCH_HEADER,
)

_JACO2_HEADER = """<!--
  Kinova JACO2 6-DoF spherical-wrist arm with the two-finger hand (j2s6s200) for joinjax.
  GENERATED FILE, do not edit: written by scripts/build_robot_mjcf.py from the official URDF
    {distribution} {version}: {urdf}
    sha256 {sha}
  Regenerate (from the repository root, with that package installed):
    python scripts/build_robot_mjcf.py {name}

  Joints (qpos order): {joints}
    Joints 1, 4 and 6 are continuous in the URDF (limited="false" here); 2, 3 and 5 carry the
    URDF's ranges (off-centre: the URDF's zero is not Kinova's "home").
    The root body `base` is the URDF root (the mounting frame); it has no joints (welded).
    Every body frame is the URDF frame of the link it is named after; qpos0 = 0.
    The fingers are fixed joints in the URDF (at 0, open), so they ride on j2s6s200_link_6.
  Sites: the URDF frames of the same names, exact (checked against Pinocchio in
    tests/robots/test_new_robots.py). j2s6s200_end_effector is the tool frame: x along the
    approach (link_6 -z), the fingers on its +-y, their joint axes along its z.
  Collision geometry (class {name}_collision, group 3): one box per link fitted to the URDF
    collision meshes, contype 0 / conaffinity 0 like kinova_gen3.xml (the planner places them
    itself; the world model opts them into contacts). Densities give each box its URDF link
    masses (inertias are the boxes', approximate).
  Quaternions are (w, x, y, z).
-->
"""

JACO2 = Recipe(
    name="jaco2",
    distribution="example-robot-data",
    urdf="cmeel.prefix/share/example-robot-data/robots/kinova_description/robots/kinova.urdf",
    root="base",
    qpos_order=tuple(f"j2s6s200_joint_{i}" for i in range(1, 7)),
    freeze=(),
    sites=(
        "base", "j2s6s200_link_base",
        *(f"j2s6s200_link_{i}" for i in range(1, 7)),
        "j2s6s200_end_effector",
        "j2s6s200_link_finger_1", "j2s6s200_link_finger_tip_1",
        "j2s6s200_link_finger_2", "j2s6s200_link_finger_tip_2",
    ),  # fmt: skip
    geoms=(
        ("col_link_base", ("j2s6s200_link_base",)),
        *((f"col_link_{i}", (f"j2s6s200_link_{i}",)) for i in range(1, 6)),
        ("col_hand", ("j2s6s200_link_6",)),
        ("col_finger_1", ("j2s6s200_link_finger_1", "j2s6s200_link_finger_tip_1")),
        ("col_finger_2", ("j2s6s200_link_finger_2", "j2s6s200_link_finger_tip_2")),
    ),
    header=_JACO2_HEADER,
    contype=0,
    conaffinity=0,
)

_TIAGO_HEADER = """<!--
  PAL Robotics TIAGo (PMB-2 differential-drive base, torso lift, 7-DoF arm, Hey5 hand, pan-tilt
  head with an Xtion RGB-D camera) for joinjax.
  GENERATED FILE, do not edit: written by scripts/build_robot_mjcf.py from the official URDF
    {distribution} {version}: {urdf}
    sha256 {sha}
  Regenerate (from the repository root, with that package installed):
    python scripts/build_robot_mjcf.py {name}

  Joints (qpos order): {joints}
    base_x, base_y, base_yaw: the planar base (slides along world x, y; hinge about world z),
      unlimited, as stretch3.xml; base_footprint's frame is the URDF base_footprint frame
      (z = 0 on the floor). The differential drive is not modelled: its wheels are frozen and
      the planar joints stand in for the drive (the planner's base pose is x, y, yaw).
    Every body frame is the URDF frame of the link it is named after; qpos0 = 0.
    Frozen at 0: the wheels (continuous) and every Hey5 hand joint (hand_*: the open hand).
  Sites: the URDF frames of the same names, exact (checked against Pinocchio in
    tests/robots/test_new_robots.py), and grasp_center, the tool frame: no URDF frame but
    hand_grasping_frame (on the palm's surface at the finger roots) moved 3 cm along its +y,
    in front of the palm, where the closing Hey5 holds the object (the recipe says why).
    xtion_rgb_optical_frame is the head camera (optical convention: z forward, x right, y down).
  Collision geometry (class {name}_collision, group 3): boxes fitted to the URDF collision
    geometry, contype 2 / conaffinity 1 as stretch3.xml (collides with default world geoms,
    never with itself). Densities give each box its URDF link masses (inertias are the boxes',
    approximate).
  Quaternions are (w, x, y, z).
-->
"""

_HEY5_FINGERS = ("index", "middle", "ring", "little")
TIAGO = Recipe(
    name="tiago",
    distribution="example-robot-data",
    urdf="cmeel.prefix/share/example-robot-data/robots/tiago_description/robots/tiago.urdf",
    root="base_footprint",
    planar_base=True,
    qpos_order=(
        "base_x", "base_y", "base_yaw",
        "torso_lift_joint",
        *(f"arm_{i}_joint" for i in range(1, 8)),
        "head_1_joint", "head_2_joint",
    ),  # fmt: skip
    freeze=("wheel_right_joint", "wheel_left_joint", "hand_*"),
    sites=(
        "base_footprint", "base_link", "torso_lift_link",
        *(f"arm_{i}_link" for i in range(1, 8)),
        "arm_tool_link", "wrist_ft_tool_link", "hand_palm_link", "hand_grasping_frame",
        "head_1_link", "head_2_link",
        "xtion_rgb_optical_frame", "xtion_depth_optical_frame",
    ),  # fmt: skip
    geoms=(
        ("col_base", ("base_link", "wheel_right_link", "wheel_left_link",
                      "caster_front_right_2_link", "caster_front_left_2_link",
                      "caster_back_right_2_link", "caster_back_left_2_link")),
        ("col_antennas", ("base_antenna_left_link", "base_antenna_right_link")),
        ("col_torso_fixed", ("torso_fixed_link", "torso_fixed_column_link")),
        ("col_torso_lift", ("torso_lift_link#0",)),
        ("col_torso_shoulder", ("torso_lift_link#1",)),
        ("col_torso_neck", ("torso_lift_link#2",)),
        ("col_head_1", ("head_1_link",)),
        ("col_head_2", ("head_2_link",)),
        *((f"col_arm_{i}", (f"arm_{i}_link",)) for i in range(1, 7)),
        ("col_wrist", ("arm_tool_link", "wrist_ft_link", "wrist_ft_tool_link")),
        ("col_palm", ("hand_palm_link",)),
        ("col_thumb", ("hand_thumb_abd_link", "hand_thumb_virtual_1_link", "hand_thumb_flex_1_link",
                       "hand_thumb_virtual_2_link", "hand_thumb_flex_2_link")),
        ("col_fingers", tuple(
            f"hand_{f}_{part}" for f in _HEY5_FINGERS
            for part in ("abd_link", "virtual_1_link", "flex_1_link", "virtual_2_link",
                         "flex_2_link", "virtual_3_link", "flex_3_link")
        )),
    ),  # fmt: skip
    header=_TIAGO_HEADER,
    # The grasp centre: where the object sits when the open Hey5 closes on it. PAL's
    # hand_grasping_frame (x along the fingers, y the palm normal on the grasping side, z across
    # the hand toward the thumb) is the point of the palm's surface at the finger roots: the
    # fingers' abduction joints are at x = -0.0135 .. 0.0035 of it, and it lies 2.4 mm inside
    # col_palm (whose grasping face is at y = +0.0024) and 1.1 cm in front of the finger plane
    # (col_fingers spans y = -0.022 .. -0.0053, col_thumb -0.0127 .. +0.0074). The flex joints
    # curl the fingers (and the thumb) toward +y, so the object they close on lies in front of
    # the palm: grasp_center is 3 cm along +y, 2.8 cm clear of col_palm's face and 2.3 cm of
    # col_thumb's (the middle of a 5 cm part resting on the palm; points of the part up to
    # 1.8 cm toward the palm clear Phase 3's 5 mm box margin), at the same x (between col_thumb's
    # centre, x = -0.022, and col_fingers', x = +0.046) and z (the palm's centre line: col_palm's
    # centre is at z = +0.0035, the four finger roots average z = -0.0027).
    offset_sites=(("grasp_center", "hand_grasping_frame", (0.0, 0.03, 0.0)),),
)

RECIPES = {r.name: r for r in (STRETCH3, JACO2, TIAGO)}


# ----------------------------------------------------------------------------- math


def rpy_to_mat(rpy) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx  # URDF: R = Rz(yaw) Ry(pitch) Rx(roll)


def make_T(R=None, p=None) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


def mat_to_quat(R: np.ndarray) -> np.ndarray:
    """(w, x, y, z) of a rotation matrix (Shepperd), sign fixed so the largest |component| > 0."""
    m = R
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    if q[int(np.argmax(np.abs(q)))] < 0:
        q = -q
    return q


def fmt(x: float) -> str:
    """Shortest round-trip repr of a float64 ("0" for zeros)."""
    x = float(x)
    if x == 0.0:
        return "0"
    s = repr(x)
    return s[:-2] if s.endswith(".0") else s


def fmt_vec(v) -> str:
    return " ".join(fmt(x) for x in v)


def fmt_um(x: float) -> str:
    """Geometry value rounded to 1e-6 m."""
    r = round(float(x), 6)
    return fmt(0.0 if r == 0 else r)


def fmt_size_up(x: float) -> str:
    """Half-size rounded up to 1e-6 m plus 1e-6 (covers the rounding of the centre)."""
    return fmt((math.ceil(float(x) * 1e6 - 1e-6) + 1) / 1e6)


# ----------------------------------------------------------------------------- URDF


def urdf_path(recipe: Recipe) -> str:
    """The recipe's URDF in the installed distribution (`importlib.metadata`), or a clear error."""
    try:
        dist = importlib.metadata.distribution(recipe.distribution)
    except importlib.metadata.PackageNotFoundError:
        raise SystemExit(
            f"{recipe.name}: the URDF comes from the pip package {recipe.distribution!r}, which is not "
            f"installed; pip install {recipe.distribution} (joinjax's `robots` extra)"
        ) from None
    path = str(dist.locate_file(recipe.urdf))
    if not os.path.isfile(path):
        raise SystemExit(f"{recipe.name}: {recipe.distribution} has no {recipe.urdf}")
    return path


def _origin(el) -> np.ndarray:
    origin = el.find("origin")
    xyz = [float(v) for v in origin.get("xyz", "0 0 0").split()] if origin is not None else [0.0] * 3
    rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()] if origin is not None else [0.0] * 3
    return make_T(rpy_to_mat(rpy), xyz)


class Urdf:
    def __init__(self, path: str, root: str):
        self.path = path
        self.dir = os.path.dirname(path)
        tree = ET.parse(path).getroot()
        self.links = {el.get("name"): el for el in tree.findall("link")}
        self.joints = {}
        self.children: dict[str, list[str]] = {}
        parents = set()
        for el in tree.findall("joint"):
            name = el.get("name")
            axis_el = el.find("axis")
            axis = [float(v) for v in axis_el.get("xyz").split()] if axis_el is not None else [1.0, 0.0, 0.0]
            lim = el.find("limit")
            limit = (float(lim.get("lower", "0")), float(lim.get("upper", "0"))) if lim is not None else None
            j = dict(
                name=name,
                type=el.get("type"),
                parent=el.find("parent").get("link"),
                child=el.find("child").get("link"),
                T=_origin(el),
                axis=np.array(axis),
                limit=limit,
            )
            self.joints[name] = j
            self.children.setdefault(j["parent"], []).append(name)
            parents.add(j["child"])
        roots = [n for n in self.links if n not in parents]
        assert roots == [root], roots

    def mass(self, link: str) -> float:
        m = self.links[link.split("#")[0]].find("inertial/mass")
        return float(m.get("value")) if m is not None else 0.0

    def mesh_file(self, filename: str) -> str:
        """A mesh path: relative to the URDF, or ``package://PKG/rest`` resolved against the
        nearest folder above the URDF named PKG (the ROS share layout)."""
        if filename.startswith("package://"):
            pkg, rest = filename[len("package://") :].split("/", 1)
            d = self.dir
            while os.path.basename(d) != pkg:
                parent = os.path.dirname(d)
                if parent == d:
                    raise FileNotFoundError(f"{filename}: no folder {pkg!r} above {self.dir}")
                d = parent
            return os.path.join(d, rest)
        return os.path.normpath(os.path.join(self.dir, filename))

    def collision_points(self, link: str) -> np.ndarray:
        """Vertices (N, 3) of the link's collision geometry in the link frame (``link#k``: only
        its k-th <collision> element)."""
        import trimesh

        name, _, index = link.partition("#")
        cols = self.links[name].findall("collision")
        if index:
            cols = [cols[int(index)]]
        pts = []
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
        for col in cols:
            T = _origin(col)
            g = col.find("geometry")
            mesh, box, sphere, cyl = g.find("mesh"), g.find("box"), g.find("sphere"), g.find("cylinder")
            if mesh is not None:
                fn = self.mesh_file(mesh.get("filename"))
                v = np.asarray(trimesh.load(fn, force="mesh", process=False).vertices, dtype=np.float64)
                if mesh.get("scale"):
                    v = v * np.array([float(s) for s in mesh.get("scale").split()])
            elif box is not None:
                h = np.array([float(s) for s in box.get("size").split()]) / 2
                v = corners * h
            elif sphere is not None:
                r = float(sphere.get("radius"))
                v = corners * r
            elif cyl is not None:
                r, half_len = float(cyl.get("radius")), float(cyl.get("length")) / 2
                v = corners * np.array([r, r, half_len])
            else:
                raise ValueError(f"unsupported collision geometry in {link}")
            pts.append(v @ T[:3, :3].T + T[:3, 3])
        if not pts:
            raise ValueError(f"link {link} has no collision geometry")
        return np.concatenate(pts)


# ----------------------------------------------------------------------------- tree


class Body:
    def __init__(self, name, parent, T_parent_body, joints):
        self.name = name
        self.parent = parent
        self.T = T_parent_body  # pose in the parent body frame
        self.joints = joints  # list of dicts: name, type, axis, range
        self.links: dict[str, np.ndarray] = {}  # URDF link -> pose in this body frame
        self.children: list[Body] = []
        self.geoms: list[dict] = []


def _frozen(recipe: Recipe, j: dict) -> bool:
    return j["type"] == "fixed" or any(fnmatch.fnmatchcase(j["name"], p) for p in recipe.freeze)


def build_tree(u: Urdf, recipe: Recipe):
    base_joints = []
    if recipe.planar_base:
        base_joints = [
            dict(name="base_x", type="slide", axis=np.array([1.0, 0, 0]), range=None),
            dict(name="base_y", type="slide", axis=np.array([0, 1.0, 0]), range=None),
            dict(name="base_yaw", type="hinge", axis=np.array([0, 0, 1.0]), range=None),
        ]
    base = Body(recipe.root, None, np.eye(4), base_joints)
    bodies = [base]
    arm = {}
    tele = recipe.telescope
    kept = set(recipe.qpos_order)

    def visit(body: Body, link: str, T_body_link: np.ndarray):
        body.links[link] = T_body_link
        for jn in u.children.get(link, []):
            j = u.joints[jn]
            if _frozen(recipe, j):
                visit(body, j["child"], T_body_link @ j["T"])
            elif tele is not None and jn == tele.chain[0]:
                # merge the telescoping chain into one slide, exact when each joint is q/n
                n_chain = len(tele.chain)
                T_l4_l0 = np.eye(4)
                v = np.zeros(3)
                lo = hi = 0.0
                cur = link
                for name in tele.chain:
                    jj = u.joints[name]
                    assert jj["parent"] == cur and jj["type"] == "prismatic", name
                    T_l4_l0 = T_l4_l0 @ jj["T"]
                    v += T_l4_l0[:3, :3] @ jj["axis"] / n_chain
                    lo += jj["limit"][0]
                    hi += jj["limit"][1]
                    cur = jj["child"]
                    arm.setdefault("T_l4_link_q0", {})[cur] = T_l4_l0.copy()
                    arm.setdefault("rate", {})[cur] = (tele.chain.index(name) + 1) / n_chain
                R = T_l4_l0[:3, :3]
                axis = R.T @ v
                arm.update(T_l4_l0=T_l4_l0, v_l4=v, axis=axis, range=(round(lo, 12), round(hi, 12)), last=cur)
                child = Body(
                    cur,
                    body,
                    T_body_link @ T_l4_l0,
                    [dict(name=tele.joint, type="slide", axis=axis / np.linalg.norm(axis), range=arm["range"])],
                )
                body.children.append(child)
                bodies.append(child)
                visit(child, cur, np.eye(4))
            elif jn in kept:
                assert j["type"] in ("revolute", "prismatic", "continuous"), jn
                child = Body(
                    j["child"],
                    body,
                    T_body_link @ j["T"],
                    [
                        dict(
                            name=jn,
                            type="slide" if j["type"] == "prismatic" else "hinge",
                            axis=j["axis"],
                            range=None if j["type"] == "continuous" else j["limit"],
                        )
                    ],
                )
                body.children.append(child)
                bodies.append(child)
                visit(child, j["child"], np.eye(4))
            else:
                raise ValueError(f"{recipe.name}: movable joint {jn} ({j['type']}) is neither kept nor frozen")

    visit(base, recipe.root, np.eye(4))
    _order_children(base, recipe.qpos_order)
    order = [jt["name"] for b in _dfs(base) for jt in b.joints]
    assert tuple(order) == recipe.qpos_order, order
    return base, bodies, arm


def _order_children(body: Body, qpos_order) -> int:
    """Sort every body's children (stable) by the first qpos index in their subtree, so that
    MuJoCo's depth-first joint order is the recipe's; returns that index for ``body``."""
    keys = [_order_children(c, qpos_order) for c in body.children]
    body.children = [c for _, c in sorted(zip(keys, body.children), key=lambda kc: kc[0])]
    own = [qpos_order.index(jt["name"]) for jt in body.joints]
    return min(own + keys + [len(qpos_order)])


def _dfs(body: Body):
    yield body
    for c in body.children:
        yield from _dfs(c)


def body_of(bodies, link):
    link = link.split("#")[0]
    for b in bodies:
        if link in b.links:
            return b
    raise KeyError(link)


# ----------------------------------------------------------------------------- geometry


def fit_box(points_body: np.ndarray, frames: list[np.ndarray]):
    """Smallest-volume axis-aligned box over candidate frames (4x4 poses in the body frame)."""
    best = None
    for F in frames:
        R, p = F[:3, :3], F[:3, 3]
        loc = (points_body - p) @ R  # into the candidate frame
        lo, hi = loc.min(axis=0), loc.max(axis=0)
        vol = float(np.prod(hi - lo))
        if best is None or vol < best[0] - 1e-12:
            centre = p + R @ ((lo + hi) / 2)
            best = (vol, centre, R, (hi - lo) / 2)
    return best


def _arm_boxes(u: Urdf, bodies, arm, tele: Telescope):
    """The outer box (on the body of ``outer_tube``) and the inner box (on the chain's last
    link's body), both in the tubes' frames.

    Along the arm axis z (link_arm_l4 z; the l3..l0 frames are parallel to it to ~1e-15 rad):
      outer: z from the l4 tube's back to F = the front of the inner tubes at q = 0;
      inner: z from F - (z of l0 at q_max - z of l0 at 0) to the inner tubes' largest front in the
             l0 frame, cross-section = the largest inner tube's.
    Every inner tube point is then inside one of the two for every q in [0, q_max].
    """
    q_max = arm["range"][1]
    lift = body_of(bodies, tele.outer_tube)
    T_lift_l4 = lift.links[tele.outer_tube]
    l4 = u.collision_points(tele.outer_tube)
    inner_l4 = {}  # tube -> (points in l4 frame at q=0, rate)
    for t in tele.inner_tubes:
        T = arm["T_l4_link_q0"][t]
        inner_l4[t] = (u.collision_points(t) @ T[:3, :3].T + T[:3, 3], arm["rate"][t])
    F = max(p[:, 2].max() for p, _ in inner_l4.values())
    lo = l4.min(axis=0)
    hi = l4.max(axis=0)
    hi[2] = max(hi[2], F)
    for p, _ in inner_l4.values():  # outer box also holds the inner tubes' cross-sections
        lo[:2] = np.minimum(lo[:2], p[:, :2].min(axis=0))
        hi[:2] = np.maximum(hi[:2], p[:, :2].max(axis=0))
    outer = dict(
        centre=T_lift_l4[:3, :3] @ ((lo + hi) / 2) + T_lift_l4[:3, 3],
        R=T_lift_l4[:3, :3],
        half=(hi - lo) / 2,
        mass=u.mass(tele.outer_tube),
    )

    # inner box in the l0 frame: tube k sits at (rate_k - 1) q relative to l0 along the axis
    T_l4_l0 = arm["T_l4_l0"]
    R0, p0 = T_l4_l0[:3, :3], T_l4_l0[:3, 3]
    v0 = R0.T @ arm["v_l4"]  # axis in the l0 frame (unit to ~1e-30)
    pts = []
    for p, rate in inner_l4.values():
        loc0 = (p - p0) @ R0
        pts += [loc0, loc0 + (rate - 1.0) * q_max * v0]
    pts = np.concatenate(pts)
    ilo, ihi = pts.min(axis=0), pts.max(axis=0)
    # back end: at q_max it reaches back to z = F (l4 frame): z_l0 = F - z_l4(l0 origin at q_max).
    # Tube points further back at some q lie at z_l4 <= F, inside the outer box (whose back is
    # behind every inner tube's back, checked here), so the inner box need not reach them.
    assert min(p[:, 2].min() for p, _ in inner_l4.values()) >= lo[2]
    ilo[2] = F - (p0[2] + q_max * arm["v_l4"][2])
    inner = dict(
        centre=(ilo + ihi) / 2,
        R=np.eye(3),
        half=(ihi - ilo) / 2,
        mass=sum(u.mass(t) for t in tele.inner_tubes),
    )
    return outer, inner


def add_geoms(u: Urdf, bodies, arm, recipe: Recipe):
    tele = recipe.telescope
    special = {}
    if tele is not None:
        outer, inner = _arm_boxes(u, bodies, arm, tele)
        special = {
            tele.outer_geom: (body_of(bodies, tele.outer_tube), outer),
            tele.inner_geom: (body_of(bodies, arm["last"]), inner),
        }
    for name, links in recipe.geoms:
        if links is None:
            body, g = special[name]
        else:
            body = body_of(bodies, links[0])
            pts = []
            for ln in links:
                key = ln.split("#")[0]
                assert key in body.links, (name, ln)
                T = body.links[key]
                pts.append(u.collision_points(ln) @ T[:3, :3].T + T[:3, 3])
            pts = np.concatenate(pts)
            frames = [np.eye(4)] + [body.links[ln.split("#")[0]] for ln in links]
            _, centre, R, half = fit_box(pts, frames)
            g = dict(centre=centre, R=R, half=half, mass=sum(u.mass(ln) for ln in links if "#" not in ln))
            if any("#" in ln for ln in links):  # a link split over several boxes: its mass by volume
                g["mass_share"] = {ln.split("#")[0] for ln in links if "#" in ln}
        g["name"] = name
        body.geoms.append(g)
    _share_split_masses(u, bodies)


def _share_split_masses(u: Urdf, bodies):
    """A link split over several boxes (``link#k``) gives each its share of the link's URDF
    mass in proportion to the boxes' volumes."""
    split: dict[str, list[dict]] = {}
    for b in bodies:
        for g in b.geoms:
            for ln in g.pop("mass_share", ()):
                split.setdefault(ln, []).append(g)
    for ln, geoms in split.items():
        vols = [float(np.prod(2 * g["half"])) for g in geoms]
        for g, vol in zip(geoms, vols):
            g["mass"] += u.mass(ln) * vol / sum(vols)


# ----------------------------------------------------------------------------- output


def pose_attrs(T: np.ndarray) -> str:
    s = ""
    p = T[:3, 3]
    if np.any(p != 0.0):
        s += f' pos="{fmt_vec(p)}"'
    if not np.array_equal(T[:3, :3], np.eye(3)):
        s += f' quat="{fmt_vec(mat_to_quat(T[:3, :3]))}"'
    return s


def geom_xml(g, cls: str) -> str:
    half = g["half"]
    vol = float(np.prod(2 * half))
    density = g["mass"] / vol if g["mass"] > 0 else 1000.0
    s = f'<geom name="{g["name"]}" class="{cls}" type="box"'
    s += f' size="{" ".join(fmt_size_up(h) for h in half)}"'
    s += f' pos="{" ".join(fmt_um(c) for c in g["centre"])}"'
    if not np.array_equal(g["R"], np.eye(3)):
        s += f' quat="{fmt_vec(mat_to_quat(g["R"]))}"'
    s += f' density="{float(f"{density:.6g}")!r}"/>'
    return s


def emit_body(body: Body, depth: int, out: list[str], recipe: Recipe):
    ind = "  " * depth
    out.append(f'{ind}<body name="{body.name}"{pose_attrs(body.T)}>')
    for jt in body.joints:
        s = f'{ind}  <joint name="{jt["name"]}" type="{jt["type"]}" axis="{fmt_vec(jt["axis"])}"'
        s += f' range="{fmt(jt["range"][0])} {fmt(jt["range"][1])}"/>' if jt["range"] else ' limited="false"/>'
        out.append(s)
    for site in recipe.sites:
        if site in body.links:
            out.append(f'{ind}  <site name="{site}" class="{recipe.name}_frame"{pose_attrs(body.links[site])}/>')
    for site, frame, offset in recipe.offset_sites:
        if frame in body.links:
            T = body.links[frame] @ make_T(p=np.asarray(offset, np.float64))
            out.append(f'{ind}  <site name="{site}" class="{recipe.name}_frame"{pose_attrs(T)}/>')
    for g in body.geoms:
        out.append(f"{ind}  {geom_xml(g, recipe.name + '_collision')}")
    for c in body.children:
        emit_body(c, depth + 1, out, recipe)
    out.append(f"{ind}</body>")


def _header_fields(recipe: Recipe, path: str, arm: dict) -> dict:
    with open(path, "rb") as f:
        sha = hashlib.sha256(f.read()).hexdigest()
    names = recipe.qpos_order
    lines = [" ".join(names[i : i + 5]) for i in range(0, len(names), 5)]
    fields = dict(
        name=recipe.name,
        distribution=recipe.distribution,
        version=importlib.metadata.version(recipe.distribution),
        urdf=recipe.urdf,
        sha=sha,
        joints=("\n" + " " * 23).join(lines),
    )
    if arm:
        n = arm["axis"] / np.linalg.norm(arm["axis"])
        fields["telescope_axis"] = " ".join(f"{x:.3g}" for x in n)
    return fields


def generate(recipe: Recipe) -> str:
    path = urdf_path(recipe)
    u = Urdf(path, recipe.root)
    base, bodies, arm = build_tree(u, recipe)
    add_geoms(u, bodies, arm, recipe)
    head = recipe.header.format(**_header_fields(recipe, path, arm))
    out = [head.rstrip("\n"), f'<mujoco model="{recipe.name}">']
    out.append('  <compiler angle="radian" inertiafromgeom="true"/>')
    out.append("  <default>")
    out.append(f'    <default class="{recipe.name}_collision">')
    out.append(
        f'      <geom type="box" contype="{recipe.contype}" conaffinity="{recipe.conaffinity}" group="{recipe.group}" '
        'rgba="0.55 0.6 0.7 0.5"/>'
    )
    out.append("    </default>")
    out.append(f'    <default class="{recipe.name}_frame">')
    out.append('      <site size="0.01" group="4" rgba="1 0.4 0 1"/>')
    out.append("    </default>")
    out.append("  </default>")
    out.append("  <worldbody>")
    emit_body(base, 2, out, recipe)
    out.append("  </worldbody>")
    out.append("</mujoco>")
    return "\n".join(out) + "\n"


def write(recipe: Recipe, out: str) -> None:
    text = generate(recipe)
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    with open(out, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)
    print(f"wrote {out}")


def main(argv: list[str]) -> int:
    args = argv[1:]
    if args == ["--all"]:
        args = list(RECIPES)
    if not args or any(a.startswith("-") for a in args):
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    if len(args) == 2 and args[0] in RECIPES and args[1] not in RECIPES:  # ROBOT OUT.xml
        write(RECIPES[args[0]], args[1])
        return 0
    unknown = [a for a in args if a not in RECIPES]
    if unknown:
        print(f"unknown robot(s) {unknown}; recipes: {', '.join(RECIPES)}", file=sys.stderr)
        return 2
    for name in args:
        write(RECIPES[name], os.path.join(ASSETS, f"{name}.xml"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
