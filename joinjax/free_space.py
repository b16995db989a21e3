"""The floor's free space for the complement's base: which base positions it can drive to.

Phase 2's ``drive`` filter and the executor's path both come from one occupancy map, built on
the host once per scene (obstacles and start pose) and passed to the jitted Phase 2 as a
traced array of fixed shape (``FreeSpaceConfig.size`` squared cells: a shape bucket).

The map is ROTATION-SAFE: a cell is free when the robot, turning in place about its base origin
there at any heading, clears every obstacle. Each footprint sphere s (centre c_s in the base
frame, radius r_s) sweeps, when the base turns, the disc of radius

    rho_s = ||c_s,xy|| + r_s                                   about the base origin,

at heights [z_s - r_s, z_s + r_s]. An obstacle o (its planar projection P_o, its heights
[z_o-, z_o+]) then needs the clearance

    R_o = max { rho_s : [z_s - r_s, z_s + r_s] overlaps [z_o-, z_o+] } + margin,

so the base body may pass under a table top that only the mast must keep away from, while the
table's legs keep the whole base away. A cell c is free iff  d(c, P_o) >= R_o  for every o,
d the planar distance (negative inside). The drivable set is the 8-connected component of the
free cells that holds the start cell (`scipy.ndimage.label`); `shortest_path` is Dijkstra on
that component (`scipy.sparse.csgraph`), shortened by line-of-sight shortcuts through free
cells, and the executor drives it (turn to face, translate, ..., turn to the goal heading).

Everything here is numpy on the host except `drivable_at`, the kernel's lookup (JAX).
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from joinjax.errors import JoinError

__all__ = ["FreeSpaceConfig", "FreeSpace", "build_free_space", "covers", "drivable_at", "map_bounds", "shortest_path",
           "sweep_radii", "NoDrivePath", "unrestricted"]  # fmt: skip


class NoDrivePath(JoinError):
    """No path through the free space joins the start and the goal."""


@dataclass(frozen=True)
class FreeSpaceConfig:
    """Settings of the free-space map (each field's ``#:`` comment says what it is)."""

    #: cells per side (a static shape: the map is padded to it)
    size: int = 256
    #: m: the finest cell side, coarsened when the region does not fit ``size`` cells
    resolution: float = 0.025
    #: m: clearance added to every obstacle's R_o
    margin: float = 0.02
    #: m: room around the obstacles, the start and the candidate grid
    padding: float = 0.5
    #: m: the map reaches at most this far from the start
    max_range: float = 6.0
    #: False: a map where everything is drivable (the ``drive`` filter off)
    enabled: bool = True

    def __post_init__(self):
        if self.size < 8 or self.resolution <= 0 or self.margin < 0 or self.padding < 0:
            raise ValueError(
                "FreeSpaceConfig: size must be >= 8, resolution > 0, margin and padding >= 0 "
                f"(got size={self.size}, resolution={self.resolution}, margin={self.margin}, padding={self.padding})"
            )


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class FreeSpace:
    """The drivable map: ``drivable[i, j]`` is cell (x = origin_x + (i + 1/2) res, y = origin_y
    + (j + 1/2) res), True when it is free AND connected to the start."""

    drivable: jax.Array  # [size, size] bool
    origin: jax.Array  # [2] m, the map's lower-left corner in the world
    resolution: jax.Array  # [] m per cell

    def cell_center(self, i, j) -> np.ndarray:
        return np.asarray(self.origin, np.float64) + (np.stack([i, j], -1) + 0.5) * float(self.resolution)


def unrestricted(size: int = 256) -> FreeSpace:
    """A map on which every position is drivable (the filter off; also outside its extent)."""
    return FreeSpace(np.ones((size, size), bool), np.array([-1e4, -1e4]), np.array(2e4 / size))


def drivable_at(free: FreeSpace, p_xy) -> jax.Array:
    """Whether the planar position ``p_xy`` [2] (world) lies in a drivable cell (JAX; False
    outside the map, except for an `unrestricted` map)."""
    ij = jnp.floor((p_xy - free.origin) / free.resolution).astype(jnp.int32)
    n = free.drivable.shape[0]
    inside = jnp.all((ij >= 0) & (ij < n))
    ij = jnp.clip(ij, 0, n - 1)
    return inside & free.drivable[ij[0], ij[1]]


# ----------------------------------------------------------------------------- host side
def sweep_radii(centres_base, radii) -> np.ndarray:
    """Per sphere (rho_s, z_lo, z_hi): the disc it sweeps turning about the base origin, and its
    heights (``centres_base`` [n, 3] in the base frame, ``radii`` [n])."""
    c = np.asarray(centres_base, np.float64).reshape(-1, 3)
    r = np.asarray(radii, np.float64).reshape(-1)
    return np.stack([np.linalg.norm(c[:, :2], axis=1) + r, c[:, 2] - r, c[:, 2] + r], axis=-1)


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (counter-clockwise, Andrew's monotone chain) of planar points [n, 2]."""
    pts = np.unique(np.round(points, 9), axis=0)
    if len(pts) <= 2:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Planar distance of points p [P, 2] to the segment [a, b]."""
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-18), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def _polygon_distance(p: np.ndarray, hull: np.ndarray) -> np.ndarray:
    """Signed planar distance of points p [P, 2] to a convex polygon (negative inside)."""
    if len(hull) == 1:
        return np.linalg.norm(p - hull[0], axis=1)
    if len(hull) == 2:
        return _segment_distance(p, hull[0], hull[1])
    edges = [(hull[k], hull[(k + 1) % len(hull)]) for k in range(len(hull))]
    d = np.min([_segment_distance(p, a, b) for a, b in edges], axis=0)
    inside = np.all([(b[0] - a[0]) * (p[:, 1] - a[1]) - (b[1] - a[1]) * (p[:, 0] - a[0]) >= 0 for a, b in edges], axis=0)
    return np.where(inside, -d, d)


def _obstacles(world):
    """(kind, planar shape, z_lo, z_hi) of every valid primitive of a `CollisionWorld`."""
    out = []
    w = jax.tree.map(np.asarray, world)
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1], indexing="ij")).reshape(3, -1).T
    for k in np.flatnonzero(w.box_valid):
        corners = w.box_center[k] + (signs * w.box_half[k]) @ w.box_rot[k].T
        out.append(("poly", _hull(corners[:, :2]), float(corners[:, 2].min()), float(corners[:, 2].max())))
    for k in np.flatnonzero(w.cap_valid):
        a, b, r = w.cap_a[k], w.cap_b[k], float(w.cap_radius[k])
        out.append(("capsule", (a[:2], b[:2], r), min(a[2], b[2]) - r, max(a[2], b[2]) + r))
    return out


def _needs(world, sweep: np.ndarray, margin: float):
    """(kind, shape, R_o, planar bounding box lo [2], hi [2]) of every obstacle some sphere meets."""
    out = []
    for kind, shape, z_lo, z_hi in _obstacles(world):
        overlap = (sweep[:, 1] < z_hi) & (sweep[:, 2] > z_lo)
        if not overlap.any():
            continue
        need = float(sweep[overlap, 0].max()) + margin
        if kind == "poly":
            lo, hi = shape.min(0), shape.max(0)
        else:
            a, b, r = shape
            lo, hi = np.minimum(a, b) - r, np.maximum(a, b) + r
        out.append((kind, shape, need, lo, hi))
    return out


def _distance(kind, shape, p: np.ndarray) -> np.ndarray:
    if kind == "poly":
        return _polygon_distance(p, shape)
    a, b, r = shape
    return _segment_distance(p, a, b) - r


def clearance_slack(points_xy, world, sweep: np.ndarray, margin: float) -> np.ndarray:
    """min_o ( d(p, P_o) - R_o ) for planar points [P, 2] (>= 0: free; see the module docstring).
    Obstacles no sphere's heights overlap are ignored (+inf when none counts)."""
    p = np.asarray(points_xy, np.float64).reshape(-1, 2)
    slack = np.full(len(p), np.inf)
    for kind, shape, need, _, _ in _needs(world, np.asarray(sweep), margin):
        slack = np.minimum(slack, _distance(kind, shape, p) - need)
    return slack


def _free_cells(world, sweep: np.ndarray, margin: float, origin: np.ndarray, res: float, n: int) -> np.ndarray:
    """The free cells [n, n] of a map: each obstacle is evaluated only on the cells within R_o of
    its bounding box (elsewhere d >= R_o holds anyway), the same verdicts as `clearance_slack`."""
    free = np.ones((n, n), bool)
    for kind, shape, need, lo, hi in _needs(world, sweep, margin):
        i0, j0 = np.maximum(np.floor((lo - need - origin) / res).astype(int) - 1, 0)
        i1, j1 = np.minimum(np.ceil((hi + need - origin) / res).astype(int) + 1, n)
        if i0 >= i1 or j0 >= j1:
            continue
        ii, jj = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1), indexing="ij")
        centres = origin + (np.stack([ii.ravel(), jj.ravel()], -1) + 0.5) * res
        ok = (_distance(kind, shape, centres) >= need).reshape(ii.shape)
        free[i0:i1, j0:j1] &= ok
    return free


def map_bounds(world, start_xy, region_xy=None, extent: float = 0.0, cfg: FreeSpaceConfig = FreeSpaceConfig()):
    """(lo [2], hi [2]) the map covers: the obstacles' planar extent, the start and the region
    ``region_xy`` +- ``extent`` (the candidate grid), padded by ``cfg.padding`` and clipped to
    ``cfg.max_range`` around the start."""
    start = np.asarray(start_xy, np.float64).reshape(2)
    pts = [start[None]]
    for kind, shape, _, _ in _obstacles(world):
        pts.append(shape if kind == "poly" else np.stack([shape[0], shape[1]]) + np.array([[-1], [1]]) * shape[2])
    if region_xy is not None:
        region = np.asarray(region_xy, np.float64).reshape(2)
        pts.append(region + np.array([[-1, -1], [1, 1]]) * extent * np.sqrt(2.0))
    allp = np.concatenate([np.asarray(p, np.float64).reshape(-1, 2) for p in pts])
    lo = np.maximum(allp.min(0) - cfg.padding, start - cfg.max_range)
    hi = np.minimum(allp.max(0) + cfg.padding, start + cfg.max_range)
    return lo, hi


def build_free_space(world, sweep: np.ndarray, start_xy, cfg: FreeSpaceConfig = FreeSpaceConfig(), *,
                     region_xy=None, extent: float = 0.0) -> FreeSpace:  # fmt: skip
    """The drivable map of ``world`` (the obstacles the base and mast meet, e.g. the planner's
    body obstacles) for a robot with per-sphere `sweep_radii` ``sweep``, starting at ``start_xy``.

    The map covers `map_bounds`; its cell side is ``cfg.resolution`` or coarser so that it fits
    ``cfg.size`` cells. An empty component (the start itself not free) drives nowhere.
    """
    from scipy import ndimage

    if not cfg.enabled:
        return unrestricted(cfg.size)
    start = np.asarray(start_xy, np.float64).reshape(2)
    if not np.all(np.isfinite(start)) or (region_xy is not None and not np.all(np.isfinite(region_xy))):
        raise ValueError(f"build_free_space: the start {start} and the region {region_xy} must be finite")
    lo, hi = map_bounds(world, start, region_xy, extent, cfg)
    res = max(cfg.resolution, float(np.max(hi - lo)) / cfg.size)
    origin = (lo + hi) / 2 - res * cfg.size / 2
    free = _free_cells(world, np.asarray(sweep, np.float64), cfg.margin, origin, res, cfg.size)
    labels, _ = ndimage.label(free, structure=np.ones((3, 3), bool))
    s = np.floor((start - origin) / res).astype(int)
    comp = labels[s[0], s[1]] if np.all((s >= 0) & (s < cfg.size)) else 0
    drivable = (labels == comp) if comp > 0 else np.zeros_like(free)
    return FreeSpace(drivable, origin, np.array(res))


def covers(free: FreeSpace, region_xy, extent: float) -> bool:
    """Whether the map holds the whole square ``region_xy`` +- ``extent`` (rotated anyhow)."""
    n = np.asarray(free.drivable).shape[0]
    lo = np.asarray(free.origin, np.float64)
    hi = lo + n * float(free.resolution)
    r = extent * np.sqrt(2.0)
    region = np.asarray(region_xy, np.float64)
    return bool(np.all(region - r >= lo) and np.all(region + r <= hi))


def _cell(free: FreeSpace, p_xy) -> tuple[int, int]:
    ij = np.floor((np.asarray(p_xy, np.float64) - np.asarray(free.origin)) / float(free.resolution)).astype(int)
    return int(ij[0]), int(ij[1])


def _line_free(drivable: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    n = int(max(abs(b[0] - a[0]), abs(b[1] - a[1]))) * 2 + 1
    t = np.linspace(0.0, 1.0, n + 1)
    i = np.rint(a[0] + t * (b[0] - a[0])).astype(int)
    j = np.rint(a[1] + t * (b[1] - a[1])).astype(int)
    return bool(np.all(drivable[i, j]))


_TREES: dict = {}  # `_dijkstra_from`'s memo: (drivable bytes, start cell) -> (cells, idx, pred)


def _dijkstra_from(drivable: np.ndarray, s: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(cells [m, 2], idx [n, n] (cell -> node, -1 off the map), pred [m]): the 8-connected graph
    of the drivable cells (edge weight the step length) and its shortest-path tree from cell
    ``s`` (scipy's dijkstra predecessors). Memoized per exact map and start (the drives of one
    trial all start at the summon pose): a pure function of them."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    key = (drivable.shape, drivable.tobytes(), s)
    hit = _TREES.get(key)
    if hit is not None:
        return hit
    n = drivable.shape[0]
    idx = -np.ones((n, n), int)
    cells = np.argwhere(drivable)
    idx[cells[:, 0], cells[:, 1]] = np.arange(len(cells))
    rows, cols, w = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        a = cells
        b = cells + (di, dj)
        ok = (b[:, 0] >= 0) & (b[:, 0] < n) & (b[:, 1] >= 0) & (b[:, 1] < n)
        a, b = a[ok], b[ok]
        ok = drivable[b[:, 0], b[:, 1]]
        a, b = a[ok], b[ok]
        rows.append(idx[a[:, 0], a[:, 1]])
        cols.append(idx[b[:, 0], b[:, 1]])
        w.append(np.full(len(a), np.hypot(di, dj)))
    m = len(cells)
    graph = coo_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))), shape=(m, m)).tocsr()
    _, pred = dijkstra(graph, directed=False, indices=idx[s], return_predecessors=True)
    for arr in (cells, idx, pred):
        arr.setflags(write=False)
    while len(_TREES) >= 4:
        _TREES.pop(next(iter(_TREES)))
    _TREES[key] = (cells, idx, pred)
    return cells, idx, pred


def shortest_path(free: FreeSpace, start_xy, goal_xy) -> np.ndarray:
    """Waypoints [k, 2] (world, the goal last, the start not included) of the shortest path
    through the drivable cells, shortcut where the straight line stays in drivable cells.
    Raises `NoDrivePath` when the start or the goal is not drivable."""
    drivable = np.asarray(free.drivable, bool)
    n = drivable.shape[0]
    s, g = _cell(free, start_xy), _cell(free, goal_xy)
    for name, c in (("start", s), ("goal", g)):
        if not (0 <= c[0] < n and 0 <= c[1] < n and drivable[c]):
            raise NoDrivePath(f"the {name} {np.round(np.asarray(start_xy if name == 'start' else goal_xy), 3)} "
                              "is not in the start's free component of the floor")  # fmt: skip
    cells, idx, pred = _dijkstra_from(drivable, s)
    chain = [idx[g]]
    while chain[-1] != idx[s]:
        chain.append(pred[chain[-1]])
    path = [tuple(cells[k]) for k in chain[::-1]]
    # line-of-sight shortcuts: keep the farthest visible cell each time
    keep, k = [], 0
    while k < len(path) - 1:
        j = len(path) - 1
        while j > k + 1 and not _line_free(drivable, path[k], path[j]):
            j -= 1
        keep.append(j)
        k = j
    pts = [free.cell_center(*path[j]) for j in keep[:-1]]
    return np.array(pts + [np.asarray(goal_xy, np.float64)]).reshape(-1, 2)
