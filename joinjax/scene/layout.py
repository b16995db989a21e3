"""Layout of a scene build: the table, the wheelchair and the furniture (the layout stream's draws)
and the objects on the table (the main stream's draws), each redrawn until nothing penetrates.

A mixin of `joinjax.scene.build._Builder`: it reads ``self.cfg``, ``self.rng``, ``self.layout_rng``
and sets ``T_world_table``, ``T_world_wheelchair``, ``T_world_obstacle`` (see `joinjax.scene.world`
for the draw order).
"""

from __future__ import annotations

import mujoco
import numpy as np

from joinjax.scene import _se3
from joinjax.scene.errors import SceneError
from joinjax.scene.primitives import PENETRATION_TOL, Atom, aabb_half, atoms, min_distance, object_atoms


class _Layout:
    # ------------------------------------------------------------------ layout: table, wheelchair, furniture
    def layout_uniform(self, a: float, size=None):
        """U[-a, a] from the layout stream (zeros for the nominal scene)."""
        if self.layout_rng is None or a == 0:
            return 0.0 if size is None else np.zeros(size)
        return self.layout_rng.uniform(-a, a, size)

    def table_geoms(self) -> list[tuple[str, int, list[float], np.ndarray]]:
        """(name, MuJoCo type, half sizes, T_world_geom) of the table top and legs (or base)."""
        t = self.cfg.table
        box = mujoco.mjtGeom.mjGEOM_BOX
        out = [("table/top", box, [t.top_size[0] / 2, t.top_size[1] / 2, t.thickness / 2],
                self.T_world_table @ _se3.make_T(None, [0.0, 0.0, -t.thickness / 2]))]  # fmt: skip
        h = t.height - t.thickness
        if t.legs is None:
            T = self.T_world_table @ _se3.make_T(None, [0.0, 0.0, -t.thickness - h / 2])
            return out + [("table/base", box, [t.top_size[0] / 2, t.top_size[1] / 2, h / 2], T)]
        ox = t.top_size[0] / 2 - t.legs.inset - t.legs.size / 2
        oy = t.top_size[1] / 2 - t.legs.inset - t.legs.size / 2
        for k, (sx, sy) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1))):
            T = self.T_world_table @ _se3.make_T(None, [sx * ox, sy * oy, -t.thickness - h / 2])
            out.append((f"table/leg_{k}", box, [t.legs.size / 2, t.legs.size / 2, h / 2], T))
        return out

    def _table_atoms(self) -> list[tuple[np.ndarray, Atom]]:
        return [(T, Atom(kind, tuple(size), np.eye(4), None, name)) for name, kind, size, T in self.table_geoms()]

    def _wheelchair_atoms(self) -> list[tuple[np.ndarray, Atom]]:
        wc = self.cfg.wheelchair
        return [(self.T_world_wheelchair @ a.T, a) for prim in wc.body + wc.user for a in atoms(prim)]

    def _room_atoms(self, kind: str, skip: str | None = None) -> list[tuple[np.ndarray, Atom]]:
        return [
            (self.T_world_obstacle.get(o.name, np.eye(4)) @ a.T, a)
            for o in self.cfg.room.obstacles
            if o.kind == kind and o.name != skip
            for prim in o.geoms
            for a in atoms(prim)
        ]

    def _wheelchair_clearance(self) -> float:
        """Signed distance (m) of the wheelchair and its user to the table and the walls."""
        return min_distance(self._wheelchair_atoms(), self._table_atoms() + self._room_atoms("wall"))

    def _table_clearance(self) -> float:
        """Signed distance (m) of the table to the walls."""
        return min_distance(self._table_atoms(), self._room_atoms("wall"))

    def place_table_and_wheelchair(self) -> None:
        """T_world_table and T_world_wheelchair: nominal plus the layout draws, redrawn until the
        wheelchair and its user penetrate neither the table nor a wall (``max_tries``). The layout
        as written must not penetrate either (checked first, without a draw)."""
        cfg = self.cfg
        t, w = cfg.table, cfg.wheelchair.pose
        vt, vw = cfg.variation.table, cfg.variation.wheelchair
        tries = 1 if self.layout_rng is None or (vt == vw == type(vt)()) else cfg.variation.max_tries
        self.T_world_obstacle = {}
        self.T_world_table = _se3.se2_T(t.center[0], t.center[1], np.radians(t.yaw_deg), t.height)
        self.T_world_wheelchair = _se3.se2_T(w.xy[0], w.xy[1], np.radians(w.yaw_deg))
        d = self._table_clearance()
        if d <= -PENETRATION_TOL:
            raise SceneError(f"as written, the table penetrates a wall by {-d * 1000:.1f} mm; move table.center "
                             "(or table.yaw_deg / top_size, or the wall)", field="table.center")  # fmt: skip
        d = self._wheelchair_clearance()
        if d <= -PENETRATION_TOL:
            raise SceneError(
                f"as written, the wheelchair or its user penetrates the table or a wall by {-d * 1000:.1f} mm; "
                "move wheelchair.pose (or the table: table.center / top_size / legs)",
                field="wheelchair.pose",
            )
        for _ in range(tries):
            dt, dyt = self.layout_uniform(vt.xy, 2), self.layout_uniform(vt.yaw_deg)
            dw, dyw = self.layout_uniform(vw.xy, 2), self.layout_uniform(vw.yaw_deg)
            self.T_world_table = _se3.se2_T(t.center[0] + dt[0], t.center[1] + dt[1], np.radians(t.yaw_deg + dyt), t.height)
            self.T_world_wheelchair = _se3.se2_T(w.xy[0] + dw[0], w.xy[1] + dw[1], np.radians(w.yaw_deg + dyw))
            if tries == 1:
                return
            d = min(self._wheelchair_clearance(), self._table_clearance())
            if d > -PENETRATION_TOL:
                return
        raise SceneError(
            f"in {tries} draws of variation.table / variation.wheelchair the wheelchair or its user always "
            f"penetrates the table or a wall, or the table a wall (last: {-d * 1000:.1f} mm); reduce them or "
            "move the wheelchair",
            field="variation.wheelchair",
        )

    def place_furniture(self) -> dict[str, np.ndarray]:
        """Per obstacle a rigid world motion of its geoms (identity for walls and the nominal scene):
        a turn about the centre of its geoms' positions and an offset, redrawn (``max_tries``)
        until the piece penetrates no wall, table, wheelchair or user, nor a piece placed before it."""
        cfg = self.cfg
        out: dict[str, np.ndarray] = {o.name: np.eye(4) for o in cfg.room.obstacles}
        self.T_world_obstacle = out
        for i, o in enumerate(cfg.room.obstacles):
            if o.kind != "furniture":
                continue
            var = o.variation
            a_xy = var.xy if var is not None and var.xy is not None else cfg.variation.furniture.xy
            a_yaw = var.yaw_deg if var is not None and var.yaw_deg is not None else cfg.variation.furniture.yaw_deg
            mine = [a for prim in o.geoms for a in atoms(prim)]
            others = self._room_atoms("wall") + self._table_atoms() + self._wheelchair_atoms()
            placed = [(out[p.name] @ a.T, a) for p in cfg.room.obstacles[:i] if p.kind == "furniture"
                      for prim in p.geoms for a in atoms(prim)]  # fmt: skip
            if self.layout_rng is None or (a_xy == 0 and a_yaw == 0):  # it stays as written: it must fit so
                d = min_distance([(a.T, a) for a in mine], others + placed)
                if d <= -PENETRATION_TOL:
                    raise SceneError(
                        f"furniture {o.name!r} as written penetrates a wall, the table, the wheelchair or other "
                        f"furniture by {-d * 1000:.1f} mm; move it (room.obstacles[{i}].geoms[].pos)",
                        field=f"room.obstacles[{i}].geoms",
                    )
                continue
            c = np.mean([np.asarray(p.pos, dtype=np.float64) for p in o.geoms], axis=0)
            c[2] = 0.0
            for _ in range(cfg.variation.max_tries):
                dxy, dyaw = self.layout_uniform(a_xy, 2), self.layout_uniform(a_yaw)
                T = _se3.make_T(None, c + np.array([dxy[0], dxy[1], 0.0])) @ _se3.se2_T(0.0, 0.0, np.radians(dyaw)) @ _se3.make_T(None, -c)
                d = min_distance([(T @ a.T, a) for a in mine], others + placed)
                if d > -PENETRATION_TOL:
                    out[o.name] = T
                    break
            else:
                d0 = min_distance([(a.T, a) for a in mine], others + placed)  # as written, beside what was drawn so far
                written = (f"; as written it penetrates them too ({-d0 * 1000:.1f} mm): move it (room.obstacles[{i}].geoms[].pos)"
                           if d0 <= -PENETRATION_TOL else "")  # fmt: skip
                raise SceneError(
                    f"cannot place furniture {o.name!r} in {cfg.variation.max_tries} draws within its variation: "
                    f"it penetrates a wall, the table, the wheelchair or other furniture by {-d * 1000:.1f} mm; reduce "
                    f"its variation (room.obstacles[{i}].variation) or move it{written}",
                    field=f"room.obstacles[{i}].geoms" if written else f"room.obstacles[{i}].variation",
                )
        return out

    # ------------------------------------------------------------------ objects
    def place_objects(self) -> dict[str, np.ndarray]:
        cfg = self.cfg
        half_table = 0.5 * np.asarray(cfg.table.top_size)
        placed: dict[str, np.ndarray] = {}  # T_table_object
        for i, obj in enumerate(cfg.objects):
            atoms = object_atoms(obj)
            min_z = min(a.T[2, 3] - aabb_half(a.kind, a.size, a.T[:3, :3])[2] for _, a in atoms)
            var = obj.variation
            a_xy = var.xy if var is not None and var.xy is not None else cfg.variation.objects.xy
            a_yaw = var.yaw_deg if var is not None and var.yaw_deg is not None else cfg.variation.objects.yaw_deg
            tries = 1 if self.rng is None else cfg.variation.max_tries
            problem = ""
            for _ in range(tries):
                dxy = self.uniform(a_xy, 2)
                dyaw = self.uniform(a_yaw)
                T = _se3.make_T(
                    _se3.rot_z(np.radians(obj.yaw_deg + dyaw)),
                    np.array([obj.xy[0] + dxy[0], obj.xy[1] + dxy[1], -min_z]),
                )
                problem = self._placement_problem(obj, atoms, T, half_table, placed)
                if not problem:
                    placed[obj.name] = T
                    break
            else:
                how = "as written" if self.rng is None else f"in {tries} draws within its variation"
                raise SceneError(f"cannot place object {obj.name!r} {how}: {problem}", field=f"objects[{i}].xy")
        return {name: self.T_world_table @ T for name, T in placed.items()}

    def _placement_problem(self, obj, atoms, T_table_obj, half_table, placed) -> str:
        lo, hi = self._aabb(atoms, T_table_obj)
        if np.any(lo[:2] < -half_table - 1e-9) or np.any(hi[:2] > half_table + 1e-9):
            return (
                f"it reaches x [{lo[0]:.3f}, {hi[0]:.3f}], y [{lo[1]:.3f}, {hi[1]:.3f}] in the table frame, "
                f"beyond the table top (+-{half_table[0]:.3f}, +-{half_table[1]:.3f})"
            )
        # the walls, the furniture (placed before the objects), the wheelchair and its user
        mine = [(self.T_world_table @ T_table_obj @ a.T, a) for _, a in atoms]
        d = min_distance(mine, self._room_atoms("wall") + self._room_atoms("furniture") + self._wheelchair_atoms())
        if d < -PENETRATION_TOL:
            return f"it penetrates a wall, a piece of furniture, the wheelchair or its user by {-d * 1000:.1f} mm"
        for other_name, T_other in placed.items():
            other_atoms = object_atoms(self.cfg.object(other_name))
            olo, ohi = self._aabb(other_atoms, T_other)
            if np.any(hi < olo) or np.any(ohi < lo):
                continue
            d = min_distance([(T_table_obj @ a.T, a) for _, a in atoms], [(T_other @ a.T, a) for _, a in other_atoms])
            if d < -1e-6:
                return f"it overlaps {other_name!r} by {-d * 1000:.1f} mm"
        return ""

    @staticmethod
    def _aabb(atoms, T) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for _, a in atoms:
            Tg = T @ a.T
            h = aabb_half(a.kind, a.size, Tg[:3, :3])
            lo, hi = np.minimum(lo, Tg[:3, 3] - h), np.maximum(hi, Tg[:3, 3] + h)
        return lo, hi
