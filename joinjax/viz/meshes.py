"""MuJoCo geoms as trimesh meshes in their own frames, and several meshes as one rerun Mesh3D."""

from __future__ import annotations

import mujoco
import numpy as np

from joinjax.viz.colours import _rgba8

_FLOOR_THICKNESS = 0.002  # m


def _geom_mesh(m: mujoco.MjModel, gid: int, floor_size=None):
    """trimesh of geom ``gid`` in its own frame (None for types not drawn: hfield, mesh, sdf)."""
    import trimesh

    kind, size = int(m.geom_type[gid]), np.asarray(m.geom_size[gid], np.float64)
    G = mujoco.mjtGeom
    if kind == G.mjGEOM_BOX:
        mesh = trimesh.creation.box(extents=2 * size)
        mesh.unmerge_vertices()  # flat-shaded faces
        return mesh
    if kind == G.mjGEOM_CYLINDER:
        return trimesh.creation.cylinder(radius=size[0], height=2 * size[1], sections=32)
    if kind == G.mjGEOM_CAPSULE:
        return trimesh.creation.capsule(height=2 * size[1], radius=size[0], count=[24, 12])
    if kind == G.mjGEOM_SPHERE:
        return trimesh.creation.icosphere(subdivisions=2, radius=size[0])
    if kind == G.mjGEOM_ELLIPSOID:
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
        mesh.apply_scale(size)
        return mesh
    if kind == G.mjGEOM_PLANE:
        sx, sy = size[:2]
        if (sx <= 0 or sy <= 0) and floor_size is not None:
            sx, sy = floor_size[0] / 2, floor_size[1] / 2
        if sx <= 0 or sy <= 0:
            sx = sy = 5.0
        mesh = trimesh.creation.box(extents=[2 * sx, 2 * sy, _FLOOR_THICKNESS])
        mesh.apply_translation([0.0, 0.0, -_FLOOR_THICKNESS / 2])
        mesh.unmerge_vertices()
        return mesh
    return None


def _mesh3d(rr, parts):
    """One Mesh3D of several (trimesh, rgba in [0, 1]) parts, coloured per vertex."""
    verts, faces, normals, colours = [], [], [], []
    n = 0
    for mesh, rgba in parts:
        verts.append(np.asarray(mesh.vertices, np.float32))
        faces.append(np.asarray(mesh.faces, np.uint32) + n)
        normals.append(np.asarray(mesh.vertex_normals, np.float32))
        colours.append(np.tile(np.array(_rgba8(rgba), np.uint8), (len(mesh.vertices), 1)))
        n += len(mesh.vertices)
    return rr.Mesh3D(vertex_positions=np.concatenate(verts), triangle_indices=np.concatenate(faces),
                     vertex_normals=np.concatenate(normals), vertex_colors=np.concatenate(colours))  # fmt: skip
