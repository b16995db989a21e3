"""What the Lie-group libraries lack: Fibonacci sphere, gripper orientations, planar base poses,
one angle wrap.

Rotations and rigid transforms come from libraries: `jaxlie` (``SO3``, ``SE3``, ``SE2``; wxyz
quaternions, like MuJoCo) inside JAX and `scipy.spatial.transform.Rotation` (xyzw quaternions
unless ``scalar_first=True``) on the host. This module holds only what they do not offer: a
planar pose ``(x, y, theta)`` whose heading is NOT wrapped (jaxlie's SE2 stores a unit complex
number, so composing there would wrap theta into (-pi, pi] and change the joint value of
``base_yaw``), the 4x4 base transform of such a pose, and `wrap_angle`, the one angle wrap.

Conventions (as in `joinjax.camera`): rotations ``R_a_b`` map b-frame coordinates to a-frame
ones, ``p_a = R_a_b p_b + t_a_b``; transforms are 4x4 ``T_a_b``. A planar base pose is
``(x, y, theta)`` in the world: its frame has its origin at (x, y, 0), +z up and +x along the
heading. Everything here is a pure function that works on jax arrays (jit / vmap / grad) and on
numpy arrays (returning jax arrays).

Points and directions between frames: `joinjax.camera.transform_points` /
`transform_directions` (batched, 4x4 transforms).
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

__all__ = [
    "GOLDEN_ANGLE",
    "fibonacci_sphere",
    "fibonacci_covering_bound",
    "rotation_from_approach_roll",
    "rot_z",
    "se3",
    "T_world_base_from_pose",
    "compose_planar",
    "invert_planar",
    "wrap_angle",
]

#: pi (3 - sqrt 5), the golden angle (rad): the azimuth step of the Fibonacci spiral
GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))

#: |a . reference| above which `rotation_from_approach_roll` switches to the fallback axis
PARALLEL_TOL = 1.0 - 1e-6


def fibonacci_sphere(n: int, dtype=None):
    """``n`` near-uniform unit vectors ``[n, 3]`` on S^2: the golden-angle (Fibonacci) spiral.

        z_k = 1 - (2k + 1) / n,   r_k = sqrt(1 - z_k^2),   psi_k = k * GOLDEN_ANGLE,
        u_k = (r_k cos psi_k, r_k sin psi_k, z_k),          k = 0 .. n-1

    The z_k are the centres of n equal-area bands (Archimedes: area is uniform in z), so each
    point owns area 4 pi / n; the golden-angle azimuths never line up, giving a near-hexagonal
    pattern (Gonzalez 2010, "Measurement of areas on a sphere using Fibonacci and latitude-
    longitude lattices"). u_0 sits 1/n below the north pole, u_{n-1} above the south pole;
    no point sits exactly on a pole. ``n`` is static (a Python int).
    """
    n = int(n)
    if n < 1:
        raise ValueError(f"fibonacci_sphere needs n >= 1, got {n}")
    k = np.arange(n, dtype=np.float64)
    z = 1.0 - (2.0 * k + 1.0) / n
    r = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    psi = k * GOLDEN_ANGLE
    u = np.stack([r * np.cos(psi), r * np.sin(psi), z], axis=-1)
    return jnp.asarray(u, dtype=dtype if dtype is not None else jnp.result_type(float))


def fibonacci_covering_bound(n: int) -> float:
    """A bound (rad) on the covering radius of `fibonacci_sphere(n)`: every unit vector lies
    within this angle of one of the n directions.

    Lower limit for ANY n points: n caps of angular radius rho must cover the sphere,
    n * 2 pi (1 - cos rho) >= 4 pi, so rho_min = arccos(1 - 2 / n) (0.2506 rad for n = 64). A
    perfect hexagonal tiling with the same area per point has covering radius
    sqrt(2 pi / (3 sqrt 3)) = 1.0996 times the equal-area disc radius; the spiral's cells are
    distorted hexagons (worst near the poles): its exact covering radius (the largest
    circumradius of its spherical Delaunay triangles) rises from 1.28 rho_min (n = 4) to a
    plateau of 1.364 rho_min (n >= 256); for n = 64 it is 0.3414 rad. This returns
    1.4 * arccos(1 - 2 / n) (0.3510 rad for n = 64); tests/test_grasp.py checks it exactly
    (Delaunay circumcentres) and by random sampling.
    """
    return 1.4 * math.acos(1.0 - 2.0 / n)


def rotation_from_approach_roll(a, phi, reference=(0.0, 0.0, 1.0), fallback=(1.0, 0.0, 0.0)):
    """Gripper orientation ``R[..., 3, 3]`` (columns x, y, z) with approach axis ``a`` and roll ``phi``.

    The columns follow the Stretch SG3 grasp frame ``link_grasp_center``:
    x = approach axis (palm -> fingertips), y = finger-closing axis (from the right finger to
    the left), z = normal of the finger plane. With reference axis ``r`` (default +z, "up" of
    the frame ``a`` is given in):

        x   = a / ||a||
        z_0 = normalize(r - (r . x) x)     (r projected orthogonal to x; ``fallback`` replaces
                                            r when |r . x| > PARALLEL_TOL)
        y_0 = z_0 x x
        y   = cos(phi) y_0 + sin(phi) z_0,   z = -sin(phi) y_0 + cos(phi) z_0

    i.e. ``R = [x, y_0, z_0] Rx(phi)``: at phi = 0 the finger-plane normal points as far "up" as
    it can, the fingers close horizontally; phi turns the gripper right-handedly about ``a``.
    For the Stretch this makes phi the wrist-roll joint angle whenever the wrist pitch is off
    its +-pi/2 singularity (the roll-0 grasp frame has its z axis up-projected too).
    ``a`` and ``phi`` broadcast; ``a`` need not be unit (it must be non-zero).
    """
    a = jnp.asarray(a)
    dtype = jnp.result_type(a.dtype, float)
    a = a.astype(dtype)
    phi = jnp.asarray(phi, dtype)
    x = a / jnp.linalg.norm(a, axis=-1, keepdims=True)
    r = jnp.asarray(reference, dtype)
    r = r / jnp.linalg.norm(r)
    f = jnp.asarray(fallback, dtype)
    parallel = jnp.abs(jnp.sum(x * r, axis=-1, keepdims=True)) > PARALLEL_TOL
    ref = jnp.where(parallel, f, r)
    z0 = ref - jnp.sum(ref * x, axis=-1, keepdims=True) * x
    z0 = z0 / jnp.linalg.norm(z0, axis=-1, keepdims=True)
    y0 = jnp.cross(z0, x)
    c, s = jnp.cos(phi)[..., None], jnp.sin(phi)[..., None]
    y = c * y0 + s * z0
    z = -s * y0 + c * z0
    x, y, z = jnp.broadcast_arrays(x, y, z)
    return jnp.stack([x, y, z], axis=-1)


def rot_z(theta):
    """Rotation ``[..., 3, 3]`` by ``theta`` about +z."""
    theta = jnp.asarray(theta, jnp.result_type(jnp.asarray(theta).dtype, float))
    c, s = jnp.cos(theta), jnp.sin(theta)
    zero, one = jnp.zeros_like(c), jnp.ones_like(c)
    return jnp.stack([jnp.stack([c, -s, zero], -1), jnp.stack([s, c, zero], -1), jnp.stack([zero, zero, one], -1)], -2)


def se3(R, p):
    """4x4 transforms ``[..., 4, 4]`` from rotations ``R[..., 3, 3]`` and translations ``p[..., 3]``."""
    R, p = jnp.asarray(R), jnp.asarray(p)
    dtype = jnp.result_type(R.dtype, p.dtype, float)
    batch = jnp.broadcast_shapes(R.shape[:-2], p.shape[:-1])
    R = jnp.broadcast_to(R.astype(dtype), batch + (3, 3))
    p = jnp.broadcast_to(p.astype(dtype), batch + (3,))
    top = jnp.concatenate([R, p[..., None]], axis=-1)
    bottom = jnp.broadcast_to(jnp.asarray([0.0, 0.0, 0.0, 1.0], dtype), batch + (1, 4))
    return jnp.concatenate([top, bottom], axis=-2)


def T_world_base_from_pose(pose):
    """``T_world_base[..., 4, 4]`` of a planar base pose ``(x, y, theta)[..., 3]`` (origin on the floor)."""
    pose = jnp.asarray(pose)
    pose = pose.astype(jnp.result_type(pose.dtype, float))
    p = jnp.concatenate([pose[..., :2], jnp.zeros_like(pose[..., :1])], axis=-1)
    return se3(rot_z(pose[..., 2]), p)


def _xp(*arrays):
    """numpy for host inputs (floats, lists, numpy arrays), jax.numpy when any input is a jax array."""
    import jax

    return jnp if any(isinstance(a, jax.Array) for a in arrays) else np


def wrap_angle(a):
    """Angle(s) wrapped into [-pi, pi): ``(a + pi) mod 2 pi - pi``.

    Host inputs (floats, lists, numpy) give float64 numpy (a 0-d input gives a numpy float); a
    jax array gives a jax array of its dtype (traceable: jit / vmap / grad).
    """
    xp = _xp(a)
    a = xp.asarray(a, dtype=np.float64) if xp is np else a
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def compose_planar(pose_world_a, pose_a_b, *, wrap: bool = False):
    """Planar composition ``(x, y, theta)`` of frame b in the world, b given in frame a:

        x = x_a + cos(theta_a) x_b - sin(theta_a) y_b,  y = y_a + sin(theta_a) x_b + cos(theta_a) y_b,
        theta = theta_a + theta_b      (``wrap``: `wrap_angle` of it; else not wrapped)

    Broadcasts over leading axes. Host inputs give float64 numpy; jax inputs give jax arrays.
    """
    xp = _xp(pose_world_a, pose_a_b)
    pa, pb = xp.asarray(pose_world_a), xp.asarray(pose_a_b)
    if xp is np:
        pa, pb = pa.astype(np.float64), pb.astype(np.float64)
    c, s = xp.cos(pa[..., 2]), xp.sin(pa[..., 2])
    x = pa[..., 0] + c * pb[..., 0] - s * pb[..., 1]
    y = pa[..., 1] + s * pb[..., 0] + c * pb[..., 1]
    theta = pa[..., 2] + pb[..., 2]
    return xp.stack([x, y, wrap_angle(theta) if wrap else theta], axis=-1)


def invert_planar(pose, *, wrap: bool = False):
    """The inverse planar pose: ``compose_planar(pose, invert_planar(pose)) = (0, 0, 0)``:

        x' = -(cos(theta) x + sin(theta) y),   y' = sin(theta) x - cos(theta) y,   theta' = -theta
    """
    xp = _xp(pose)
    p = xp.asarray(pose)
    if xp is np:
        p = p.astype(np.float64)
    c, s = xp.cos(p[..., 2]), xp.sin(p[..., 2])
    theta = -p[..., 2]
    return xp.stack([-(c * p[..., 0] + s * p[..., 1]), s * p[..., 0] - c * p[..., 1],
                     wrap_angle(theta) if wrap else theta], axis=-1)  # fmt: skip
