#!/usr/bin/env python
"""Generate assets/robots/stretch3.xml (MJCF) from the official Stretch 3 URDF.

Source: the installed `hello-robot-stretch-urdf` package (module `stretch_urdf`), file
SE3/stretch_description_SE3_eoa_wrist_dw3_tool_sg3.urdf (DexWrist 3 + SG3 gripper).

    python scripts/build_stretch_mjcf.py            # rewrite assets/robots/stretch3.xml
    python scripts/build_stretch_mjcf.py OUT.xml    # write elsewhere (the test regenerates this way)

What the generator does (all float64, deterministic; the output depends only on the URDF file
and its meshes):

* Walks the URDF tree from base_link, folding fixed joints (and the joints this model freezes:
  the continuous wheel joints and the 0..0 gripper finger joints, at 0) into the current body
  and opening a new MuJoCo body at each actuated joint. A body's pos/quat is the composition of
  the URDF fixed transforms up to and including that joint's <origin>; the joint sits at the
  body origin with the URDF axis, so MuJoCo's body frame equals the URDF child-link frame.
* Replaces the floating base by three planar joints base_x, base_y (slides) and base_yaw (hinge)
  on base_link, whose frame is the URDF base_link frame (z = 0 on the floor).
* Merges the four telescoping prismatic joints joint_arm_l3..l0 into one slide `joint_arm` whose
  value is their sum: with each URDF joint at q/4 the pose of link_arm_l0 in link_arm_l4 is
  exactly  R = R3 R2 R1 R0 (constant),  p(q) = p(0) + q v,  v = (R3 a3 + R3R2 a2 + R3R2R1 a1 +
  R3R2R1R0 a0) / 4, so the joint axis (in the link_arm_l0 frame) is R^T v.
* Writes a site at every frame listed in SITES at its exact URDF pose (quaternions with full
  repr precision).
* Fits one box per geom in GEOMS around the URDF collision geometry (STL meshes loaded with
  trimesh, <box>/<sphere> primitives as their bounding corners) transformed into the body frame:
  the axis-aligned box of the vertices in whichever candidate frame (the body frame or a source
  link's frame) gives the smallest volume. The telescoping arm is covered by a fixed outer box
  (col_arm_outer, the l4 tube, reaching forward to the retracted inner tubes' front) and a
  moving inner box (col_arm_inner, the l3..l1 tubes, reaching back far enough to meet the outer
  box at full extension), see _arm_boxes.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import math
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np
from scipy.spatial.transform import Rotation

URDF_REL = "SE3/stretch_description_SE3_eoa_wrist_dw3_tool_sg3.urdf"
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_OUT = os.path.join(REPO, "assets", "robots", "stretch3.xml")

#: URDF joints kept as MuJoCo joints (besides the merged arm), in the required qpos order.
ACTUATED = (
    "joint_lift",
    "joint_wrist_yaw",
    "joint_wrist_pitch",
    "joint_wrist_roll",
    "joint_head_pan",
    "joint_head_tilt",
)
ARM_CHAIN = ("joint_arm_l3", "joint_arm_l2", "joint_arm_l1", "joint_arm_l0")
QPOS_ORDER = (
    "base_x", "base_y", "base_yaw",
    "joint_lift", "joint_arm",
    "joint_wrist_yaw", "joint_wrist_pitch", "joint_wrist_roll",
    "joint_head_pan", "joint_head_tilt",
)  # fmt: skip

SITES = (
    "base_link",
    "link_mast",
    "link_lift",
    "link_arm_l4",
    "link_arm_l0",
    "link_wrist_yaw",
    "link_wrist_pitch",
    "link_wrist_roll",
    "link_gripper_s3_body",
    "link_grasp_center",
    "link_gripper_fingertip_left",
    "link_gripper_fingertip_right",
    "link_head_pan",
    "link_head_tilt",
    "camera_color_optical_frame",
    "camera_depth_optical_frame",
    "gripper_camera_color_optical_frame",
)

#: geom name -> URDF links whose collision geometry it encloses (all fixed in one body).
#: col_arm_outer / col_arm_inner are built by _arm_boxes instead.
GEOMS = (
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
)
ARM_INNER_TUBES = ("link_arm_l3", "link_arm_l2", "link_arm_l1")

#: collision bitmasks: robot geoms collide with default-mask world geoms (contype=conaffinity=1)
#: but never with each other: (2 & 1) | (2 & 1) == 0.
CONTYPE, CONAFFINITY, GROUP = 2, 1, 3


# ----------------------------------------------------------------------------- math


def rpy_to_mat(rpy) -> np.ndarray:
    """URDF: R = Rz(yaw) Ry(pitch) Rx(roll) (scipy's extrinsic "xyz")."""
    return Rotation.from_euler("xyz", rpy).as_matrix()


def make_T(R=None, p=None) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


def mat_to_quat(R: np.ndarray) -> np.ndarray:
    """(w, x, y, z) of a rotation matrix (scipy's, reordered), sign fixed so the largest |component| > 0."""
    q = Rotation.from_matrix(R).as_quat(scalar_first=True)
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


class Urdf:
    def __init__(self, path: str):
        self.path = path
        self.dir = os.path.dirname(path)
        root = ET.parse(path).getroot()
        self.links = {el.get("name"): el for el in root.findall("link")}
        self.joints = {}
        self.children: dict[str, list[str]] = {}
        parents = set()
        for el in root.findall("joint"):
            name = el.get("name")
            origin = el.find("origin")
            xyz = [float(v) for v in origin.get("xyz", "0 0 0").split()] if origin is not None else [0.0] * 3
            rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()] if origin is not None else [0.0] * 3
            axis_el = el.find("axis")
            axis = [float(v) for v in axis_el.get("xyz").split()] if axis_el is not None else [1.0, 0.0, 0.0]
            lim = el.find("limit")
            limit = (float(lim.get("lower", "0")), float(lim.get("upper", "0"))) if lim is not None else None
            j = dict(
                name=name,
                type=el.get("type"),
                parent=el.find("parent").get("link"),
                child=el.find("child").get("link"),
                T=make_T(rpy_to_mat(rpy), xyz),
                axis=np.array(axis),
                limit=limit,
            )
            self.joints[name] = j
            self.children.setdefault(j["parent"], []).append(name)
            parents.add(j["child"])
        roots = [n for n in self.links if n not in parents]
        assert roots == ["base_link"], roots

    def mass(self, link: str) -> float:
        m = self.links[link].find("inertial/mass")
        return float(m.get("value")) if m is not None else 0.0

    def collision_points(self, link: str) -> np.ndarray:
        """Vertices (N, 3) of the link's collision geometry in the link frame."""
        import trimesh

        pts = []
        for col in self.links[link].findall("collision"):
            origin = col.find("origin")
            xyz = [float(v) for v in origin.get("xyz", "0 0 0").split()] if origin is not None else [0.0] * 3
            rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()] if origin is not None else [0.0] * 3
            T = make_T(rpy_to_mat(rpy), xyz)
            g = col.find("geometry")
            mesh, box, sphere = g.find("mesh"), g.find("box"), g.find("sphere")
            if mesh is not None:
                fn = os.path.normpath(os.path.join(self.dir, mesh.get("filename")))
                v = np.asarray(trimesh.load(fn, force="mesh", process=False).vertices, dtype=np.float64)
                if mesh.get("scale"):
                    v = v * np.array([float(s) for s in mesh.get("scale").split()])
            elif box is not None:
                h = np.array([float(s) for s in box.get("size").split()]) / 2
                v = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
            elif sphere is not None:
                r = float(sphere.get("radius"))
                v = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * r
            else:
                raise ValueError(f"unsupported collision geometry in {link}")
            pts.append(v @ T[:3, :3].T + T[:3, 3])
        if not pts:
            raise ValueError(f"link {link} has no collision geometry")
        return np.concatenate(pts)


def urdf_path() -> str:
    import stretch_urdf

    return os.path.join(os.path.dirname(stretch_urdf.__file__), URDF_REL)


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


def build_tree(u: Urdf):
    base = Body(
        "base_link",
        None,
        np.eye(4),
        [
            dict(name="base_x", type="slide", axis=np.array([1.0, 0, 0]), range=None),
            dict(name="base_y", type="slide", axis=np.array([0, 1.0, 0]), range=None),
            dict(name="base_yaw", type="hinge", axis=np.array([0, 0, 1.0]), range=None),
        ],
    )
    bodies = [base]
    arm = {}

    def visit(body: Body, link: str, T_body_link: np.ndarray):
        body.links[link] = T_body_link
        for jn in u.children.get(link, []):
            j = u.joints[jn]
            frozen = j["type"] == "fixed" or j["type"] == "continuous" or (
                j["type"] == "revolute" and j["limit"] is not None and j["limit"][0] == j["limit"][1] == 0.0
            )
            if frozen:
                visit(body, j["child"], T_body_link @ j["T"])
            elif jn == ARM_CHAIN[0]:
                # merge joint_arm_l3..l0 into one slide, exact when each is q/4
                T_l4_l0 = np.eye(4)
                v = np.zeros(3)
                lo = hi = 0.0
                cur = link
                for name in ARM_CHAIN:
                    jj = u.joints[name]
                    assert jj["parent"] == cur and jj["type"] == "prismatic", name
                    T_l4_l0 = T_l4_l0 @ jj["T"]
                    v += T_l4_l0[:3, :3] @ jj["axis"] / len(ARM_CHAIN)
                    lo += jj["limit"][0]
                    hi += jj["limit"][1]
                    cur = jj["child"]
                    arm.setdefault("T_l4_link_q0", {})[cur] = T_l4_l0.copy()
                    arm.setdefault("rate", {})[cur] = (ARM_CHAIN.index(name) + 1) / len(ARM_CHAIN)
                assert cur == "link_arm_l0"
                R = T_l4_l0[:3, :3]
                axis = R.T @ v
                arm.update(T_l4_l0=T_l4_l0, v_l4=v, axis=axis, range=(round(lo, 12), round(hi, 12)))
                child = Body(
                    cur,
                    body,
                    T_body_link @ T_l4_l0,
                    [dict(name="joint_arm", type="slide", axis=axis / np.linalg.norm(axis), range=arm["range"])],
                )
                body.children.append(child)
                bodies.append(child)
                visit(child, cur, np.eye(4))
            elif jn in ACTUATED:
                assert j["type"] in ("revolute", "prismatic"), jn
                child = Body(
                    j["child"],
                    body,
                    T_body_link @ j["T"],
                    [
                        dict(
                            name=jn,
                            type="hinge" if j["type"] == "revolute" else "slide",
                            axis=j["axis"],
                            range=j["limit"],
                        )
                    ],
                )
                body.children.append(child)
                bodies.append(child)
                visit(child, j["child"], np.eye(4))
            else:
                raise ValueError(f"unexpected movable joint {jn} ({j['type']})")

    visit(base, "base_link", np.eye(4))
    order = [jt["name"] for b in _dfs(base) for jt in b.joints]
    assert tuple(order) == QPOS_ORDER, order
    return base, bodies, arm


def _dfs(body: Body):
    yield body
    for c in body.children:
        yield from _dfs(c)


def body_of(bodies, link):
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


def _arm_boxes(u: Urdf, bodies, arm):
    """col_arm_outer (lift body) and col_arm_inner (link_arm_l0 body), both in the tubes' frames.

    Along the arm axis z (link_arm_l4 z; the l3..l0 frames are parallel to it to ~1e-15 rad):
      outer: z from the l4 tube's back to F = the front of the inner tubes at q = 0;
      inner: z from F - (z of l0 at q_max - z of l0 at 0) to the inner tubes' largest front in the
             l0 frame, cross-section = the largest inner tube's.
    Every inner tube point is then inside one of the two for every q in [0, q_max].
    """
    q_max = arm["range"][1]
    lift = body_of(bodies, "link_arm_l4")
    T_lift_l4 = lift.links["link_arm_l4"]
    l4 = u.collision_points("link_arm_l4")
    inner_l4 = {}  # tube -> (points in l4 frame at q=0, rate)
    for t in ARM_INNER_TUBES:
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
        mass=u.mass("link_arm_l4"),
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
        mass=sum(u.mass(t) for t in ARM_INNER_TUBES),
    )
    return outer, inner


def add_geoms(u: Urdf, bodies, arm):
    outer, inner = _arm_boxes(u, bodies, arm)
    for name, links in GEOMS:
        if name == "col_arm_outer":
            body, g = body_of(bodies, "link_arm_l4"), outer
        elif name == "col_arm_inner":
            body, g = body_of(bodies, "link_arm_l0"), inner
        else:
            body = body_of(bodies, links[0])
            pts = []
            for ln in links:
                assert ln in body.links, (name, ln)
                T = body.links[ln]
                pts.append(u.collision_points(ln) @ T[:3, :3].T + T[:3, 3])
            pts = np.concatenate(pts)
            frames = [np.eye(4)] + [body.links[ln] for ln in links]
            _, centre, R, half = fit_box(pts, frames)
            g = dict(centre=centre, R=R, half=half, mass=sum(u.mass(ln) for ln in links))
        g["name"] = name
        body.geoms.append(g)


# ----------------------------------------------------------------------------- output


def pose_attrs(T: np.ndarray) -> str:
    s = ""
    p = T[:3, 3]
    if np.any(p != 0.0):
        s += f' pos="{fmt_vec(p)}"'
    if not np.array_equal(T[:3, :3], np.eye(3)):
        s += f' quat="{fmt_vec(mat_to_quat(T[:3, :3]))}"'
    return s


def geom_xml(g) -> str:
    half = g["half"]
    vol = float(np.prod(2 * half))
    density = g["mass"] / vol if g["mass"] > 0 else 1000.0
    s = f'<geom name="{g["name"]}" class="stretch3_collision" type="box"'
    s += f' size="{" ".join(fmt_size_up(h) for h in half)}"'
    s += f' pos="{" ".join(fmt_um(c) for c in g["centre"])}"'
    if not np.array_equal(g["R"], np.eye(3)):
        s += f' quat="{fmt_vec(mat_to_quat(g["R"]))}"'
    s += f' density="{float(f"{density:.6g}")!r}"/>'
    return s


def emit_body(body: Body, depth: int, out: list[str]):
    ind = "  " * depth
    out.append(f'{ind}<body name="{body.name}"{pose_attrs(body.T)}>')
    for jt in body.joints:
        s = f'{ind}  <joint name="{jt["name"]}" type="{jt["type"]}" axis="{fmt_vec(jt["axis"])}"'
        s += f' range="{fmt(jt["range"][0])} {fmt(jt["range"][1])}"/>' if jt["range"] else ' limited="false"/>'
        out.append(s)
    for site in SITES:
        if site in body.links:
            out.append(f'{ind}  <site name="{site}" class="stretch3_frame"{pose_attrs(body.links[site])}/>')
    for g in body.geoms:
        out.append(f"{ind}  {geom_xml(g)}")
    for c in body.children:
        emit_body(c, depth + 1, out)
    out.append(f"{ind}</body>")


def generate() -> str:
    path = urdf_path()
    u = Urdf(path)
    base, bodies, arm = build_tree(u)
    add_geoms(u, bodies, arm)
    with open(path, "rb") as f:
        sha = hashlib.sha256(f.read()).hexdigest()
    version = importlib.metadata.version("hello-robot-stretch-urdf")
    n = arm["axis"] / np.linalg.norm(arm["axis"])

    head = f"""<!--
  Hello Robot Stretch 3 (DexWrist 3 + SG3 gripper) for joinjax.
  GENERATED FILE, do not edit: written by scripts/build_stretch_mjcf.py from the official URDF
    hello-robot-stretch-urdf {version}: stretch_urdf/{URDF_REL}
    sha256 {sha}
  Regenerate (from the repository root, with that package installed):
    python scripts/build_stretch_mjcf.py

  Joints (qpos order): {" ".join(QPOS_ORDER[:5])}
                       {" ".join(QPOS_ORDER[5:])}
    base_x, base_y, base_yaw: the planar base (slides along world x, y; hinge about world z),
      unlimited; base_link's frame is the URDF base_link frame (z = 0 on the floor).
    joint_arm = joint_arm_l3 + l2 + l1 + l0 (each 0..0.13 in the URDF); exact when each is q/4.
    Every body frame is the URDF frame of the link it is named after; qpos0 = 0.
    Frozen at 0: the wheels (continuous) and the gripper fingers (URDF limits 0..0).
  Facts: the lift moves link_lift along base_link +z; the arm extends link_arm_l0 along
    base_link -y (axis in the link_arm_l0 frame: {" ".join(f"{x:.3g}" for x in n)}).
  Sites: the URDF frames of the same names, exact (checked against Pinocchio in
    tests/robots/test_stretch3_model.py).
  Collision geometry (class stretch3_collision, group 3): boxes fitted to the URDF collision
    geometry, contype 2 / conaffinity 1 (collides with default world geoms, never with itself).
    The telescoping arm is col_arm_outer (fixed on the lift: the l4 tube, reaching forward to the
    retracted inner tubes) plus col_arm_inner (on link_arm_l0: the l3..l1 tubes' cross-section,
    reaching back to meet col_arm_outer at full extension), so with the arm retracted
    col_arm_inner sticks out behind the l4 tube; col_arm_l0 is the wrist end of the arm.
    Densities give each box its URDF link masses (inertias are the boxes', approximate).
  Quaternions are (w, x, y, z).
-->
"""
    out = [head.rstrip("\n"), '<mujoco model="stretch3">']
    out.append('  <compiler angle="radian" inertiafromgeom="true"/>')
    out.append("  <default>")
    out.append('    <default class="stretch3_collision">')
    out.append(
        f'      <geom type="box" contype="{CONTYPE}" conaffinity="{CONAFFINITY}" group="{GROUP}" '
        'rgba="0.55 0.6 0.7 0.5"/>'
    )
    out.append("    </default>")
    out.append('    <default class="stretch3_frame">')
    out.append('      <site size="0.01" group="4" rgba="1 0.4 0 1"/>')
    out.append("    </default>")
    out.append("  </default>")
    out.append("  <worldbody>")
    emit_body(base, 2, out)
    out.append("  </worldbody>")
    out.append("</mujoco>")
    return "\n".join(out) + "\n"


def main(argv: list[str]) -> int:
    out = argv[1] if len(argv) > 1 else DEFAULT_OUT
    text = generate()
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    with open(out, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
