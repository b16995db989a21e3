"""MJCF compilation of a scene build: one `mujoco.MjSpec` with the floor, table, room, wheelchair
and user, both robots attached (prefixes ``anchor/``, ``complement/``), the objects and the truth
sites; geom groups and colours for the ray-cast camera (`joinjax.scene.labels`).

A mixin of `joinjax.scene.build._Builder`.
"""

from __future__ import annotations

import mujoco
import numpy as np

from joinjax.robots.robot import REGISTRY, assets_dir
from joinjax.scene import _se3
from joinjax.scene.errors import SceneError
from joinjax.scene.labels import (
    ANCHOR_PREFIX,
    COMPLEMENT_PREFIX,
    GROUP_ANCHOR,
    GROUP_COMPLEMENT,
    GROUP_COMPLEMENT_HEAD,
    GROUP_ENVIRONMENT,
    GROUP_OBJECTS,
)
from joinjax.scene.primitives import Atom, atoms, part_frame

_WALL_RGBA = (0.90, 0.88, 0.84, 1.0)
_FURNITURE_RGBA = (0.55, 0.45, 0.38, 1.0)
_FLOOR_RGBA = (0.72, 0.68, 0.62, 1.0)


class _Compiler:
    # ------------------------------------------------------------------ the MuJoCo model
    def compile(self, T_world_grasp: np.ndarray, p_world_target: np.ndarray) -> tuple[mujoco.MjModel, list[str]]:
        cfg = self.cfg
        spec = mujoco.MjSpec()
        spec.modelname = f"joinjax_{cfg.name}"
        spec.compiler.degree = False
        wb = spec.worldbody
        self._added = []  # (MjsGeom, label)

        fx, fy = cfg.room.floor_size
        floor = wb.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[fx / 2, fy / 2, 0.05])
        floor.rgba = _FLOOR_RGBA
        self._added.append((floor, "floor"))

        # table
        t = cfg.table
        for name, kind, size, T in self.table_geoms():
            self._geom(wb, name, kind, size, T, t.rgba, "table", GROUP_ENVIRONMENT)

        # room
        for obstacle in cfg.room.obstacles:
            default = _WALL_RGBA if obstacle.kind == "wall" else _FURNITURE_RGBA
            k = 0
            for prim in obstacle.geoms:
                for atom in atoms(prim):
                    self._atom(wb, f"room/{obstacle.name}/{k}", atom, self.T_world_obstacle[obstacle.name], atom.rgba or default, f"room/{obstacle.name}", GROUP_ENVIRONMENT)
                    k += 1

        # wheelchair, user, anchor
        wc = cfg.wheelchair
        chair = wb.add_body(name="wheelchair", pos=self.T_world_wheelchair[:3, 3], quat=_se3.R_to_quat(self.T_world_wheelchair[:3, :3]))
        for kind, prims, rgba in (("wheelchair", wc.body, wc.rgba), ("user", wc.user, wc.user_rgba)):
            for k, prim in enumerate(prims):
                for j, atom in enumerate(atoms(prim)):
                    name = f"{kind}/{prim.name or k}" + (f"_{j}" if j else "")
                    self._atom(chair, name, atom, np.eye(4), atom.rgba or rgba, kind, GROUP_ENVIRONMENT)
        mount = chair.add_frame(pos=list(wc.anchor_mount.pos), quat=_se3.R_to_quat(_se3.rpy_deg_to_R(wc.anchor_mount.rpy_deg)))
        T_mount_base = self.anchor.spec.T_mount_base
        if T_mount_base is not None:  # the anchor's own base frame on the mount
            T_mount_base = np.asarray(T_mount_base, np.float64)
            mount = mount.add_frame(pos=list(T_mount_base[:3, 3]), quat=_se3.R_to_quat(T_mount_base[:3, :3]))
        spec.attach(_robot_spec(self.anchor.name), prefix=ANCHOR_PREFIX, frame=mount)
        spec.attach(_robot_spec(self.complement.name), prefix=COMPLEMENT_PREFIX, frame=wb.add_frame())
        head_geoms = self.complement.spec.collision_geoms.get("head", ())

        # objects
        for obj in cfg.objects:
            T_obj = self.T_world_object[obj.name]
            body = wb.add_body(name=f"object/{obj.name}", pos=T_obj[:3, 3], quat=_se3.R_to_quat(T_obj[:3, :3]))
            for part in obj.parts:
                k = 0
                for prim in part.geoms:
                    for atom in atoms(prim):
                        self._atom(body, f"object/{obj.name}/{part.name}/{k}", atom, np.eye(4), atom.rgba or obj.rgba, f"{obj.name}/{part.name}", GROUP_OBJECTS)
                        k += 1
                T_part = part_frame(part)
                body.add_site(name=f"object/{obj.name}/{part.name}", pos=T_part[:3, 3], quat=_se3.R_to_quat(T_part[:3, :3]), size=[0.01, 0.01, 0.01], group=4)
        wb.add_site(name="truth/target", pos=p_world_target, size=[0.012, 0.012, 0.012], rgba=[1, 0, 0, 1], group=4)
        wb.add_site(name="anchor/grasp_target", pos=T_world_grasp[:3, 3], quat=_se3.R_to_quat(T_world_grasp[:3, :3]), size=[0.01, 0.01, 0.01], group=4)

        # robot geoms: groups for the ray-cast camera, opaque colours
        for g in spec.geoms:
            if g.name.startswith(ANCHOR_PREFIX):
                g.group = GROUP_ANCHOR
                g.rgba = [0.25, 0.27, 0.30, 1.0]
                self._added.append((g, "anchor"))
            elif g.name.startswith(COMPLEMENT_PREFIX):
                short = g.name[len(COMPLEMENT_PREFIX) :]
                g.group = GROUP_COMPLEMENT_HEAD if short in head_geoms else GROUP_COMPLEMENT
                g.rgba = [0.15, 0.15, 0.17, 1.0] if short.startswith(("col_base", "col_mast", "col_head")) else [0.75, 0.76, 0.78, 1.0]
                self._added.append((g, "complement"))
        model = spec.compile()
        by_name = {g.name: label for g, label in self._added}
        labels = [by_name[model.geom(i).name] for i in range(model.ngeom)]
        return model, labels

    def _geom(self, body, name, kind, size, T, rgba, label, group):
        try:
            g = body.add_geom(name=name, type=kind, size=list(size) + [0.0] * (3 - len(size)), pos=T[:3, 3], quat=_se3.R_to_quat(T[:3, :3]))
        except ValueError as err:  # two generated names alike: geom "0" and the unnamed first, tube "a" and box "a_1"
            if "repeated name" not in str(err):
                raise
            where = {"wheelchair": "wheelchair.body", "user": "wheelchair.user"}.get(name.split("/", 1)[0], "scene")
            raise SceneError(f"two geoms get the MuJoCo name {name!r} (an unnamed geom is named by its index, a tube's "
                             "pieces <name>, <name>_1, ...): give them distinct names", field=where) from None  # fmt: skip
        g.rgba = list(rgba)
        g.group = group
        self._added.append((g, label))
        return g

    def _atom(self, body, name, atom: Atom, T_parent, rgba, label, group):
        return self._geom(body, name, atom.kind, atom.size, T_parent @ atom.T, rgba, label, group)


def _robot_spec(name: str) -> mujoco.MjSpec:
    """The robot's MJCF as a spec, with its registered default edit (e.g. the Gen3 tcp offset)."""
    rs = REGISTRY[name]
    spec = mujoco.MjSpec.from_file(str(assets_dir() / "robots" / rs.asset))
    if rs.edit is not None:
        rs.edit(spec)
    return spec
