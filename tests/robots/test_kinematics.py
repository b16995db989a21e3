"""Kinematics of both robots against independent references.

References: C MuJoCo `mj_kinematics` / `mj_jacSite` on the same MJCF, `mjx.kinematics`,
`pykinovagen3` (closed-form DH FK / Jacobian of the Gen3), Pinocchio on the official Stretch URDF,
central finite differences and `jax.jacfwd`.
"""

from __future__ import annotations

import os

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

import joinjax
from joinjax.errors import ShapeError, UnknownFrameError, UnknownRobotError
from joinjax.robots import kinova_gen3

pytestmark = pytest.mark.x64  # FK and Jacobians against Pinocchio / pykinovagen3 / finite differences at float64 tolerances

ROBOTS = ("kinova_gen3", "stretch3")


def random_q(robot, n, seed=0):
    """n in-limit configurations; unlimited joints in [-pi, pi], the planar base in [-2, 2] m."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    if robot.name == "stretch3":
        lo[:2], hi[:2] = -2.0, 2.0
    return rng.uniform(lo, hi, size=(n, robot.nq))


def rotation_angle(Ra, Rb):
    """Geodesic angle between rotation matrices (radians), batched."""
    c = (np.trace(np.swapaxes(Ra, -1, -2) @ Rb, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(c, -1.0, 1.0))


def mujoco_reference(robot, q, frame):
    """C MuJoCo site pose and Jacobian (mj_jacSite: world axes at the site), one configuration."""
    m = robot.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    if frame not in robot.frames:  # a body's frame (`Robot.fk` takes a body where no site has the name)
        bid = robot.body_id(frame)
        mujoco.mj_jac(m, d, jacp, jacr, d.xpos[bid], bid)
        return d.xpos[bid].copy(), d.xmat[bid].reshape(3, 3).copy(), np.vstack([jacp, jacr])
    sid = robot.frame_id(frame)
    mujoco.mj_jacSite(m, d, jacp, jacr, sid)
    return d.site_xpos[sid].copy(), d.site_xmat[sid].reshape(3, 3).copy(), np.vstack([jacp, jacr])


# ------------------------------------------------------------------ Gen3 vs pykinovagen3
def test_gen3_pinch_site_matches_pykinovagen3():
    from kinova_gen3.kinematics.forward_kinematics import forward_kinematics
    from kinova_gen3.kinematics.jacobian import jacobian

    robot = joinjax.load_robot("kinova_gen3")
    qs = random_q(robot, 200, seed=1)
    p, R, J = map(np.asarray, jax.jit(lambda x: robot.fk_jacobian(x, "pinch_site"))(qs))
    for i, q in enumerate(qs):
        p_ref, R_ref = forward_kinematics(q)
        assert np.linalg.norm(p[i] - np.asarray(p_ref).ravel()) <= 5e-5
        assert rotation_angle(R[i], np.asarray(R_ref)) <= 5e-5
        assert np.abs(J[i] - np.asarray(jacobian(q))).max() <= 5e-5


def test_gen3_tool_offset_moves_tcp_along_the_tool_axis():
    robot = joinjax.load_robot("kinova_gen3", tool_offset=0.2)
    q = random_q(robot, 20, seed=2)
    p_pinch, R_pinch = robot.fk(q, "pinch_site")
    p_tcp, R_tcp = robot.fk(q, "tcp")
    np.testing.assert_allclose(p_tcp, p_pinch + 0.2 * R_pinch[..., :, 2], atol=1e-12)
    np.testing.assert_allclose(R_tcp, R_pinch, atol=1e-12)
    # the default is the documented constant
    default = joinjax.load_robot("kinova_gen3")
    p_default, _ = default.fk(q, "tcp")
    np.testing.assert_allclose(
        p_default, p_pinch + kinova_gen3.TOOL_OFFSET * R_pinch[..., :, 2], atol=1e-12
    )
    with pytest.raises(ValueError, match="tool_offset"):
        joinjax.load_robot("kinova_gen3", tool_offset=-1.0)


# ------------------------------------------------------------------ backends vs C MuJoCo
#: the MJX backend compiles the whole model per frame (~2.5 s each here): it is checked on the tool
#: frame, the robot's last frame (the Stretch's head camera: the other branch of its tree) and the
#: last body that is no site (the Gen3's bracelet_link: its path has every joint), each once; the
#: base frame (no joint on its path) is the chain backend's test
def _mjx_frames(robot):
    bodies = [b for b in robot.body_names[1:] if b not in robot.frames]
    return tuple(dict.fromkeys((robot.tool_frame, robot.frames[-1], *bodies[-1:])))


@pytest.fixture(scope="module")
def mjx_outputs():
    """``get(name) -> (qs_c, qs_chain, {frame: (p, R, J)})``: the MJX backend on both tests' configurations
    (12 of seed 3 against C MuJoCo, 16 of seed 4 against the chain evaluator) in ONE compiled kernel per
    robot (every frame of `_mjx_frames`, both sets of configurations: one float64 MJX compilation, not two)."""
    cache = {}

    def get(name):
        if name not in cache:
            robot = joinjax.load_robot(name)
            qs_c, qs_chain = random_q(robot, 12, seed=3), random_q(robot, 16, seed=4)
            frames = _mjx_frames(robot)
            # the suite's -O0 (tests/conftest.py) with XLA:CPU's loop emitters runs MJX's per-body loops
            # in milliseconds and compiles them ~30 % faster than -O2; with its fusion emitters
            # (JOINJAX_TEST_XLA_FLAGS without --xla_cpu_use_fusion_emitters=false) -O0 runs them for
            # minutes instead of a fraction of a second, so this kernel then gets XLA's full optimisation
            loop_emitters = "--xla_cpu_use_fusion_emitters=false" in os.environ.get("XLA_FLAGS", "")
            kernel = jax.jit(lambda x: [robot.fk_jacobian(x, frame, backend="mjx") for frame in frames]
                             + [robot.fk(x, frames[-1], backend="mjx")],  # and fk alone, of the last frame
                             compiler_options={} if loop_emitters else {"xla_backend_optimization_level": 2})  # fmt: skip
            *outs, fk_last = kernel(np.concatenate([qs_c, qs_chain]))
            for a, b in zip(fk_last, outs[-1][:2], strict=True):  # fk: the pose fk_jacobian gives
                np.testing.assert_allclose(np.asarray(a), np.asarray(b), atol=1e-12)
            cache[name] = qs_c, qs_chain, {f: tuple(map(np.asarray, o)) for f, o in zip(frames, outs, strict=True)}
        return cache[name]

    return get


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("backend", ["chain", "mjx"])
def test_backends_match_c_mujoco_on_every_frame(name, backend, mjx_outputs):
    robot = joinjax.load_robot(name)
    if backend == "mjx":
        qs, _, by_frame = mjx_outputs(name)
        frames = _mjx_frames(robot)
        outs = [tuple(a[: len(qs)] for a in by_frame[frame]) for frame in frames]
    else:
        qs = random_q(robot, 50, seed=3)
        frames = robot.frames
        # every frame in one compiled kernel (one compilation, not one per frame)
        kernel = jax.jit(lambda x: [robot.fk_jacobian(x, frame, backend=backend) for frame in frames])
        outs = kernel(qs)
    for frame, out in zip(frames, outs, strict=True):
        p, R, J = map(np.asarray, out)
        assert len(p) == len(qs)
        for i, q in enumerate(qs):
            p_ref, R_ref, J_ref = mujoco_reference(robot, q, frame)
            np.testing.assert_allclose(p[i], p_ref, atol=1e-10, err_msg=frame)
            np.testing.assert_allclose(R[i], R_ref, atol=1e-10, err_msg=frame)
            np.testing.assert_allclose(J[i], J_ref, atol=1e-10, err_msg=frame)


@pytest.mark.parametrize("name", ROBOTS)
def test_chain_matches_mjx_kinematics(name, mjx_outputs):
    robot = joinjax.load_robot(name)
    qs_c, qs, by_frame = mjx_outputs(name)
    frame = robot.tool_frame
    mjx_out = [a[len(qs_c) :] for a in by_frame[frame]]
    chain_out = jax.jit(lambda x: robot.fk_jacobian(x, frame, backend="chain"))(qs)  # one kernel, not op by op
    for a, b in zip(chain_out, mjx_out, strict=True):
        assert b.shape[0] == len(qs)
        np.testing.assert_allclose(a, b, atol=1e-10)


# ------------------------------------------------------------------ Jacobian vs derivatives
def _so3_log(R):
    angle = np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return w / 2 if angle < 1e-9 else w * angle / (2 * np.sin(angle))


@pytest.mark.parametrize("name", ROBOTS)
def test_jacobian_matches_central_differences_and_jacfwd(name):
    robot = joinjax.load_robot(name)
    frame = robot.tool_frame
    h = 1e-6
    # FK, the Jacobian and jacfwd of FK's p and R ([3, 3, nv]) in ONE kernel, compiled once for
    # all configurations (not dispatched op by op per call, not one compilation per function)
    kernel = jax.jit(lambda x: (robot.fk(x, frame), robot.jacobian(x, frame), jax.jacfwd(lambda y: robot.fk(y, frame)[0])(x),
                                jax.jacfwd(lambda y: robot.fk(y, frame)[1])(x)))  # fmt: skip
    fk = lambda x: kernel(jnp.asarray(x))[0]  # noqa: E731
    for q in random_q(robot, 10, seed=5):
        (_, R), J, dp, dR = jax.tree.map(np.asarray, kernel(jnp.asarray(q)))
        J_fd = np.zeros_like(J)
        for k in range(robot.nv):
            dq = np.zeros(robot.nq)
            dq[k] = h
            p_plus, R_plus = map(np.asarray, fk(q + dq))
            p_minus, R_minus = map(np.asarray, fk(q - dq))
            J_fd[:3, k] = (p_plus - p_minus) / (2 * h)
            J_fd[3:, k] = _so3_log(R_plus @ R_minus.T) / (2 * h)  # world-frame angular velocity
        np.testing.assert_allclose(J, J_fd, atol=1e-7)

        omega_hat = np.einsum("ijk,lj->ilk", dR, R)  # dR R^T = [w]x per dof
        w = np.stack([omega_hat[2, 1], omega_hat[0, 2], omega_hat[1, 0]])
        np.testing.assert_allclose(J[:3], dp, atol=1e-12)
        np.testing.assert_allclose(J[3:], w, atol=1e-12)


# ------------------------------------------------------------------ shapes, jit, grad, dtype
@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("batch", [(), (5,), (2, 3)])
def test_batch_shapes_agree_with_single_calls(name, batch):
    robot = joinjax.load_robot(name)
    n = int(np.prod(batch)) if batch else 1
    qs = random_q(robot, n, seed=6).reshape(batch + (robot.nq,))
    p, R, J = robot.fk_jacobian(qs, robot.tool_frame)
    assert p.shape == batch + (3,) and R.shape == batch + (3, 3) and J.shape == batch + (6, robot.nv)
    flat_q = qs.reshape(-1, robot.nq)
    flat_p = np.asarray(p).reshape(-1, 3)
    flat_J = np.asarray(J).reshape(-1, 6, robot.nv)
    for i in range(n):
        p_ref, _, J_ref = mujoco_reference(robot, flat_q[i], robot.tool_frame)
        np.testing.assert_allclose(flat_p[i], p_ref, atol=1e-10)
        np.testing.assert_allclose(flat_J[i], J_ref, atol=1e-10)


def _singular_configurations():
    gen3 = joinjax.load_robot("kinova_gen3")
    stretch = joinjax.load_robot("stretch3")
    q_s = stretch.home.copy()
    q_s[stretch.joint_index("joint_arm")] = 0.0  # fully retracted
    q_s[stretch.joint_index("joint_lift")] = stretch.upper[stretch.joint_index("joint_lift")]
    q_s2 = q_s.copy()
    q_s2[stretch.joint_index("joint_lift")] = 0.0
    return [(gen3, np.zeros(7)), (gen3, np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])), (stretch, q_s), (stretch, q_s2)]


@pytest.mark.parametrize("case", range(4))
def test_gradients_finite_at_singular_configurations(case):
    robot, q = _singular_configurations()[case]
    frame = robot.tool_frame

    def scalar(x):
        p, R, J = robot.fk_jacobian(x, frame)
        # Yoshikawa manipulability with a tiny regulariser: singular exactly at these q
        m = jnp.sqrt(jnp.linalg.det(J[:3] @ J[:3].T) + 1e-12)
        return p.sum() + R.sum() + J.sum() + m

    for backend in ("chain", "mjx"):
        g = jax.jit(jax.grad(scalar))(jnp.asarray(q))
        assert np.all(np.isfinite(np.asarray(g))), backend
    J = np.asarray(robot.jacobian(q, frame))
    assert np.linalg.matrix_rank(J[:3] @ J[:3].T, tol=1e-9) <= 3


@pytest.mark.parametrize("name", ROBOTS)
def test_jit_vmap_and_grad_compose(name):
    robot = joinjax.load_robot(name)
    qs = jnp.asarray(random_q(robot, 8, seed=7))
    f = jax.jit(jax.vmap(jax.grad(lambda x: jnp.sum(robot.fk(x, robot.tool_frame)[0] ** 2))))
    g = np.asarray(f(qs))
    # d|p|^2/dq = 2 J_p^T p (the reference compiled as one kernel, not op by op)
    p, _, J = jax.jit(lambda x: robot.fk_jacobian(x, robot.tool_frame))(qs)
    np.testing.assert_allclose(g, 2 * np.einsum("bij,bi->bj", np.asarray(J[:, :3]), np.asarray(p)), atol=1e-10)


def test_float32_by_default_and_float64_with_x64():
    robot = joinjax.load_robot("kinova_gen3")
    q = np.asarray(robot.home)
    assert robot.fk(q, "tcp")[0].dtype == jnp.float64  # this module runs with x64 on (pytestmark)
    jax.config.update("jax_enable_x64", False)
    try:
        p, R = robot.fk(q, "tcp")
        J = jax.jit(lambda x: robot.jacobian(x, "tcp", backend="mjx"))(q)
        assert p.dtype == R.dtype == J.dtype == jnp.float32
        p_ref, _, _ = mujoco_reference(robot, q, "tcp")
        np.testing.assert_allclose(p, p_ref, atol=1e-5)
    finally:
        jax.config.update("jax_enable_x64", True)


# ------------------------------------------------------------------ bad input
def test_unknown_robot_names_the_choices():
    with pytest.raises(UnknownRobotError, match="kinova_gen3, stretch3"):
        joinjax.load_robot("ur5")


def test_unknown_frame_names_the_choices():
    robot = joinjax.load_robot("kinova_gen3")
    with pytest.raises(UnknownFrameError, match="pinch_site.*a body for fk / jacobian: .*shoulder_link"):
        robot.fk(robot.home, "gripper")


@pytest.mark.parametrize("shape", [(6,), (3, 8), ()])
def test_wrong_q_length_names_the_joints(shape):
    robot = joinjax.load_robot("kinova_gen3")
    with pytest.raises(ShapeError, match=r"q\[\.\.\., 7\].*joint_1"):
        robot.fk(np.zeros(shape), "tcp")


def test_unknown_backend_and_options_are_rejected():
    with pytest.raises(ValueError, match="chain"):
        joinjax.load_robot("kinova_gen3", backend="pinocchio")
    with pytest.raises(TypeError, match="no load options"):
        joinjax.load_robot("stretch3", tool_offset=0.1)


def test_a_link_that_is_no_site_is_a_frame_of_fk_and_jacobian():
    # the Gen3's shoulder_link ... bracelet_link (its URDF links) were reachable through
    # body_poses only: fk(q, "shoulder_link") was an UnknownFrameError. The chain evaluator on
    # every such link; MJX on the last (`_mjx_frames`, test_backends_match_c_mujoco_on_every_frame)
    robot, backend = joinjax.load_robot("kinova_gen3"), "chain"
    bodies = [b for b in robot.body_names[1:] if b not in robot.frames]
    assert {"shoulder_link", "half_arm_1_link", "bracelet_link"} <= set(bodies)
    assert _mjx_frames(robot)[-1] == "bracelet_link"
    qs = random_q(robot, 12, seed=11)
    outs = jax.jit(lambda x: [(robot.fk(x, b, backend=backend), robot.fk_jacobian(x, b, backend=backend)) for b in bodies])(qs)
    m = robot.mj_model
    for b, ((p_fk, R_fk), out) in zip(bodies, outs, strict=True):
        bid = robot.body_id(b)
        np.testing.assert_allclose(np.asarray(p_fk), np.asarray(out[0]), atol=1e-12)  # fk: the same frame
        np.testing.assert_allclose(np.asarray(R_fk), np.asarray(out[1]), atol=1e-12)
        for q, p, R, J in zip(qs, *map(np.asarray, out), strict=True):
            d = mujoco.MjData(m)
            d.qpos[:] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
            mujoco.mj_jac(m, d, jacp, jacr, d.xpos[bid], bid)
            np.testing.assert_allclose(p, d.xpos[bid], atol=1e-10, err_msg=b)
            np.testing.assert_allclose(R, d.xmat[bid].reshape(3, 3), atol=1e-10, err_msg=b)
            np.testing.assert_allclose(J, np.vstack([jacp, jacr]), atol=1e-10, err_msg=b)


def test_a_site_wins_over_a_body_of_the_same_name():
    robot = joinjax.load_robot("stretch3")  # every body of the Stretch has a site of its name
    assert set(robot.body_names[1:]) <= set(robot.frames)
    q = random_q(robot, 1, seed=2)[0]
    p_site, _ = robot.fk(q, "link_lift")
    d = mujoco.MjData(robot.mj_model)
    d.qpos[:] = q
    mujoco.mj_kinematics(robot.mj_model, d)
    np.testing.assert_allclose(np.asarray(p_site), d.site_xpos[robot.frame_id("link_lift")], atol=1e-10)


@pytest.mark.parametrize("name", ROBOTS)
def test_body_poses_match_c_mujoco(name):
    robot = joinjax.load_robot(name)
    qs = random_q(robot, 8, seed=8)
    p, R = map(np.asarray, jax.jit(robot.body_poses)(qs))
    for i, q in enumerate(qs):
        d = mujoco.MjData(robot.mj_model)
        d.qpos[:] = q
        mujoco.mj_kinematics(robot.mj_model, d)
        np.testing.assert_allclose(p[i], d.xpos, atol=1e-10)
        np.testing.assert_allclose(R[i], d.xmat.reshape(-1, 3, 3), atol=1e-10)


@pytest.mark.parametrize("name", ROBOTS + ("jaco2", "tiago"))
def test_a_numpy_configuration_is_evaluated_by_numpy_like_c_mujoco(name):
    # the host path the planner reads the anchor's TCP with: numpy in, numpy out, nothing traced
    robot = joinjax.load_robot(name)
    chain, tree = robot.chain(robot.tool_frame), robot.tree
    for q in random_q(robot, 6, seed=11):
        p, R, J = chain.fk_jacobian(q)
        assert all(type(a) is np.ndarray and a.dtype == np.float64 for a in (p, R, J))
        p_ref, R_ref, J_ref = mujoco_reference(robot, q, robot.tool_frame)
        np.testing.assert_allclose(p, p_ref, atol=1e-10)
        np.testing.assert_allclose(R, R_ref, atol=1e-10)
        np.testing.assert_allclose(J, J_ref, atol=1e-10)
        np.testing.assert_array_equal(chain.fk(q)[0], p)
        xs, Rs = tree.poses(q)
        d = mujoco.MjData(robot.mj_model)
        d.qpos[:] = q
        mujoco.mj_kinematics(robot.mj_model, d)
        assert type(xs) is np.ndarray
        np.testing.assert_allclose(xs, d.xpos, atol=1e-10)
        np.testing.assert_allclose(Rs, d.xmat.reshape(-1, 3, 3), atol=1e-10)
    q = random_q(robot, 1, seed=12)[0]
    q32 = q.astype(np.float32)  # numpy keeps the configuration's (floating) dtype
    for a in (*chain.fk_jacobian(q32), *tree.poses(q32)):
        assert type(a) is np.ndarray and a.dtype == np.float32
    # a JAX configuration still goes through jax.numpy, to the same numbers
    for got, want in zip(chain.fk_jacobian(jnp.asarray(q)), chain.fk_jacobian(q)):
        assert isinstance(got, jax.Array)
        np.testing.assert_allclose(np.asarray(got), want, atol=1e-12)
    # integer joint values are read as float64, not used to round the robot's parameters
    q_int = np.round(q).astype(int)
    np.testing.assert_array_equal(chain.fk(q_int)[0], chain.fk(q_int.astype(np.float64))[0])
