"""The official Stretch 3 URDF for the recordings: its links' visual meshes and a numpy FK of every link.

NOTE (issue 14 item 3): this is a second URDF parser and FK beside `joinjax.robots` (whose Stretch
is the MJCF assets/robots/stretch3.xml, with fewer links: no wheels, no telescoping l3..l1, no
visual meshes). Routing it through `Robot` needs the visual-mesh links in the MJCF model, or
Pinocchio (the `reference` extra) on the URDF; tests/test_viz.py checks this FK against the
MJCF model's bodies of the same name."""

from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from joinjax.robots import stretch3
from joinjax.viz.colours import _rgba8

_MAX_FACES = 100_000  # larger URDF visuals are drawn as their collision geometry


# ---------------------------------------------------------------------------- Stretch URDF
@dataclass(frozen=True)
class _Joint:
    name: str
    kind: str  # fixed | revolute | continuous | prismatic
    parent: str
    child: str
    T_parent_joint: np.ndarray  # [4, 4] the <origin>
    axis: np.ndarray  # [3]


class _StretchUrdf:
    """The official Stretch 3 URDF: numpy FK of every link and the links' visual meshes.

    ``link_poses(q)`` takes the joinjax configuration (`joinjax.robots.stretch3.JOINTS`): the
    planar base (x, y, yaw) places base_link; ``joint_arm`` is shared equally by the four
    telescoping joints joint_arm_l3..l0 (as in scripts/build_robot_mjcf.py); every other
    movable URDF joint (wheels, fingers) is at 0.
    """

    TOOL_FRAMES = ("link_grasp_center", "camera_color_optical_frame")
    ARM_CHAIN = ("joint_arm_l3", "joint_arm_l2", "joint_arm_l1", "joint_arm_l0")

    def __init__(self, urdf_path: Path):

        self.path = Path(urdf_path)
        root = ET.parse(self.path).getroot()
        self.root_link = "base_link"
        self.joint_names = stretch3.JOINTS
        materials = {el.get("name"): _urdf_rgba(el) for el in root.findall("material")}
        by_parent: dict[str, list[_Joint]] = {}
        for el in root.findall("joint"):
            axis_el = el.find("axis")
            axis = np.array([float(v) for v in (axis_el.get("xyz") if axis_el is not None else "1 0 0").split()])
            j = _Joint(el.get("name"), el.get("type"), el.find("parent").get("link"), el.find("child").get("link"),
                       _urdf_origin(el.find("origin")), axis)  # fmt: skip
            by_parent.setdefault(j.parent, []).append(j)
        self.joints: list[_Joint] = []  # parents before children
        stack = [self.root_link]
        while stack:
            link = stack.pop()
            for j in by_parent.get(link, []):
                self.joints.append(j)
                stack.append(j.child)
        self.meshes: dict[str, tuple] = {}
        for el in root.findall("link"):
            mesh = _link_visual(el, self.path.parent, materials)
            if mesh is not None:
                self.meshes[el.get("name")] = mesh
        links = {self.root_link} | {j.child for j in self.joints}
        for frame in self.TOOL_FRAMES:
            assert frame in links, frame
        #: links whose transform is logged: those with a mesh, the MJCF bodies and the tool frames
        bodies = ("base_link", "link_lift", "link_arm_l0", "link_wrist_yaw", "link_wrist_pitch", "link_wrist_roll",
                  "link_head_pan", "link_head_tilt")  # fmt: skip
        self.shown = tuple(sorted(set(self.meshes) | set(bodies) | set(self.TOOL_FRAMES)))

    def joint_values(self, q) -> dict[str, float]:
        q = np.asarray(q, np.float64)
        values = {n: float(v) for n, v in zip(self.joint_names, q)}
        for n in self.ARM_CHAIN:
            values[n] = values["joint_arm"] / len(self.ARM_CHAIN)
        return values

    def link_poses(self, q) -> dict[str, np.ndarray]:
        """T_world_link [4, 4] of every URDF link at the joinjax configuration ``q`` [10]."""
        values = self.joint_values(q)
        x, y, yaw = values["base_x"], values["base_y"], values["base_yaw"]
        T0 = np.eye(4)
        T0[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
        T0[:2, 3] = x, y
        poses = {self.root_link: T0}
        for j in self.joints:
            v = values.get(j.name, 0.0) if j.kind != "fixed" else 0.0
            M = np.eye(4)
            if j.kind in ("revolute", "continuous"):
                M[:3, :3] = _axis_angle(j.axis, v)
            elif j.kind == "prismatic":
                M[:3, 3] = j.axis * v
            poses[j.child] = poses[j.parent] @ j.T_parent_joint @ M
        return poses


@functools.lru_cache(maxsize=1)
def _stretch_urdf() -> _StretchUrdf:
    from joinjax._optional import require

    stretch_urdf = require("stretch_urdf", needed_for="the Stretch's meshes in rerun recordings")  # the `viz` extra


    return _StretchUrdf(Path(stretch_urdf.__file__).parent / stretch3.URDF)


def _urdf_origin(el) -> np.ndarray:
    """T_parent_child of a URDF <origin>: R = Rz(yaw) Ry(pitch) Rx(roll) (fixed axes x, y, z)."""
    xyz = [float(v) for v in el.get("xyz", "0 0 0").split()] if el is not None else [0.0] * 3
    rpy = [float(v) for v in el.get("rpy", "0 0 0").split()] if el is not None else [0.0] * 3
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()  # lower case: extrinsic, Rz Ry Rx
    T[:3, 3] = xyz
    return T


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """R = exp(angle [k]x), k = axis / |axis| (scipy's rotation vector)."""
    k = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    return Rotation.from_rotvec(angle * k).as_matrix()


def _urdf_rgba(material_el) -> tuple[int, int, int, int] | None:
    if material_el is None:
        return None
    c = material_el.find("color")
    if c is None or c.get("rgba") is None:
        return None
    return _rgba8([float(v) for v in c.get("rgba").split()])


def _link_visual(link_el, base_dir: Path, materials: dict):
    """(vertices, faces, normals, rgba) of a link's visuals in the link frame, or None."""
    import trimesh

    parts, rgba = [], None
    for vis in link_el.findall("visual"):
        geom = vis.find("geometry")
        T = _urdf_origin(vis.find("origin"))
        mesh = None
        mesh_el = geom.find("mesh") if geom is not None else None
        if mesh_el is not None:
            mesh = trimesh.load(str((base_dir / mesh_el.get("filename")).resolve()), force="mesh")
            if mesh_el.get("scale"):
                mesh.apply_scale([float(s) for s in mesh_el.get("scale").split()])
            if len(mesh.faces) > _MAX_FACES:
                mesh, T = _collision_box(link_el)
        elif geom is not None and geom.find("box") is not None:
            mesh = trimesh.creation.box(extents=[float(s) for s in geom.find("box").get("size").split()])
        if mesh is None:
            continue
        parts.append(mesh.apply_transform(T))
        mat = vis.find("material")
        colour = _urdf_rgba(mat) if mat is not None else None
        if colour is None and mat is not None:
            colour = materials.get(mat.get("name"))
        rgba = rgba or colour
    if not parts:
        return None
    mesh = trimesh.util.concatenate(parts) if len(parts) > 1 else parts[0]
    return (np.asarray(mesh.vertices, np.float32), np.asarray(mesh.faces, np.uint32),
            np.asarray(mesh.vertex_normals, np.float32), rgba or (200, 205, 220, 255))  # fmt: skip


def _collision_box(link_el):
    """The first <box> collision of a link as (trimesh, T_link_box), else a 2 cm cube."""
    import trimesh

    for col in link_el.findall("collision"):
        box = col.find("geometry/box")
        if box is not None:
            extents = [float(s) for s in box.get("size").split()]
            return trimesh.creation.box(extents=extents), _urdf_origin(col.find("origin"))
    return trimesh.creation.box(extents=[0.02, 0.02, 0.02]), np.eye(4)
