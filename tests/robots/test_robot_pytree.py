"""The `Robot` pytree and the public IK (issue 14 items 2 and 3).

References: C MuJoCo `mj_kinematics` on the same model, the robot's own eager FK, and
closed-form consequences of editing a leaf (moving the root body moves every frame by as much).
"""

from __future__ import annotations

import dataclasses
import gc
import weakref

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

import joinjax
from joinjax.errors import RobotSpecError, ShapeError
from joinjax.robots import REGISTRY, Robot
from joinjax.robots.ik import IKConfig, ik_one, solve_ik, spd_solve

pytestmark = pytest.mark.x64


def _fk(robot, q, frame):
    return robot.fk(q, frame)


def test_the_robot_is_traced_when_passed_into_jit():
    """A jitted function of the robot reads its leaves: a moved root body moves the frame by the
    same vector, with no recompilation (the topology is the static part)."""
    robot = joinjax.load_robot("stretch3")
    fk = jax.jit(_fk, static_argnums=2)
    q = robot.home
    p0, R0 = fk(robot, q, robot.tool_frame)
    shift = np.array([0.1, -0.2, 0.3])
    root = robot.body_parent.index(0, 1)  # the first child of the world
    body_pos = robot.body_pos.copy()
    body_pos[root] += shift
    moved = dataclasses.replace(robot, body_pos=body_pos)
    p1, R1 = fk(moved, q, robot.tool_frame)
    assert fk._cache_size() == 1
    np.testing.assert_allclose(np.asarray(p1) - np.asarray(p0), shift, atol=1e-12)
    np.testing.assert_allclose(R1, R0, atol=1e-12)
    # and the jitted, traced result is the C MuJoCo one
    d = mujoco.MjData(robot.mj_model)
    d.qpos[:] = q
    mujoco.mj_kinematics(robot.mj_model, d)
    np.testing.assert_allclose(p0, d.site_xpos[robot.frame_id(robot.tool_frame)], atol=1e-10)


def test_leaves_are_the_parameters_and_the_topology_is_static():
    robot = joinjax.load_robot("kinova_gen3")
    leaves, treedef = jax.tree.flatten(robot)
    assert all(isinstance(x, np.ndarray) and x.dtype == np.float64 for x in leaves)
    assert sum(x.size for x in leaves if x.shape == (robot.nq,)) >= 3 * robot.nq  # lower, upper, home
    back = jax.tree.unflatten(treedef, leaves)
    assert back.joint_names == robot.joint_names and back.body_parent == robot.body_parent
    np.testing.assert_array_equal(back.fk(robot.home, "tcp")[0], robot.fk(robot.home, "tcp")[0])


def test_a_dropped_robot_is_freed():
    """Regression: ``Robot.chain`` was an ``lru_cache`` method, which kept every robot alive."""
    spec = REGISTRY["stretch3"]
    model = mujoco.MjModel.from_xml_path(str(joinjax.robots.assets_dir() / "robots" / spec.asset))
    robot = Robot.from_model(spec, model)
    robot.chain(robot.tool_frame).fk(jnp.asarray(robot.home))
    robot.body_poses(robot.home)
    ref = weakref.ref(robot)
    del robot
    gc.collect()
    assert ref() is None


def test_roles_are_data():
    stretch, gen3 = joinjax.load_robot("stretch3"), joinjax.load_robot("kinova_gen3")
    assert [stretch.joint_names[i] for i in stretch.base_idx] == ["base_x", "base_y", "base_yaw"]
    assert stretch.camera_frame in stretch.frames and stretch.tool_frame in stretch.frames
    assert gen3.base_idx == () and gen3.arm_idx == tuple(range(7)) and gen3.camera_frame is None


def test_a_spec_naming_a_missing_joint_says_which():
    spec = REGISTRY["stretch3"]
    bad = dataclasses.replace(spec, arm_joints=("joint_lift", "joint_elbow"))
    model = joinjax.load_robot("stretch3").mj_model
    with pytest.raises(KeyError, match="joint_elbow"):
        Robot.from_model(bad, model)



def _fresh_stretch_model() -> mujoco.MjModel:
    """A compiled Stretch model of its own (the loaded robot's is shared and cached)."""
    from joinjax.robots import assets_dir

    return mujoco.MjSpec.from_file(str(assets_dir() / "robots" / REGISTRY["stretch3"].asset)).compile()


def test_a_limited_joint_with_lower_above_upper_is_a_robot_spec_error_naming_it():
    # a model edited after compiling: jnp.clip(q, 1.0, 0.1) would silently pin the lift at 0.1
    model = _fresh_stretch_model()
    j = model.joint("joint_lift").id
    assert model.jnt_limited[j]
    model.jnt_range[j] = [1.0, 0.1]
    with pytest.raises(RobotSpecError, match=r"joint_lift.*lower 1 > upper 0\.1"):
        Robot.from_model(REGISTRY["stretch3"], model)


def test_virtual_limits_with_lower_above_upper_are_a_robot_spec_error_naming_them():
    bad = dataclasses.replace(REGISTRY["stretch3"], virtual_limits=((0.3, -0.3),))
    with pytest.raises(RobotSpecError, match=r"virtual_limits.*base_x.*lower 0\.3 > upper -0\.3"):
        Robot.from_model(bad, _fresh_stretch_model())


def test_a_spec_edit_that_inverts_a_joint_range_is_a_robot_spec_error_not_an_unlimited_joint(monkeypatch):
    # MuJoCo's autolimits compiles range [1.0, 0.1] as an UNLIMITED joint (jnt_limited 0), silently
    def inverted_lift(spec, **options):
        spec.joint("joint_lift").range = [1.0, 0.1]

    broken = dataclasses.replace(REGISTRY["stretch3"], name="stretch3_inverted", edit=inverted_lift)
    monkeypatch.setitem(REGISTRY, "stretch3_inverted", broken)  # a new name: the loader's cache is untouched
    with pytest.raises(RobotSpecError, match=r"stretch3_inverted.*joint_lift.*lower 1 > upper 0\.1"):
        joinjax.load_robot("stretch3_inverted")

# ----------------------------------------------------------------------------- public IK


def _reachable(robot, seed=0):
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    q_true = rng.uniform(lo, hi)
    q0 = np.clip(q_true + rng.normal(0.0, 0.15, robot.nq), lo, hi)
    return q_true, q0


def test_ik_one_under_jit_with_the_robot_as_argument_reaches_an_fk_target():
    robot = joinjax.load_robot("kinova_gen3")
    q_true, q0 = _reachable(robot)
    p, R = robot.fk(q_true, "tcp")
    cfg = IKConfig(iterations=60, pos_tol=1e-6, rot_tol=1e-6)
    active = np.arange(robot.nq)
    kernel = jax.jit(ik_one, static_argnums=(1, 6))
    r = kernel(robot, "tcp", active, jnp.asarray(q0), p, R, cfg)
    assert bool(r.converged), (float(r.pos_err), float(r.rot_err))
    p_r, R_r = robot.fk(r.q, "tcp")
    np.testing.assert_allclose(p_r, p, atol=1e-6)
    np.testing.assert_allclose(R_r, R, atol=1e-5)
    # the wrapper is the same kernel, vmapped
    w = solve_ik(robot, "tcp", p, R, q_init=q0, config=cfg)
    np.testing.assert_allclose(w.q, r.q, atol=1e-12)


@pytest.mark.parametrize("n", [1, 2, 3, 6])
def test_spd_solve_is_the_solution_of_the_system(n):
    """Against numpy's LU on random damped J J^T systems (float64, batched under vmap), reading
    only the lower triangle; a semi-definite system (lambda = 0, rank n - 1) stays finite."""
    rng = np.random.default_rng(n)
    J = rng.normal(size=(64, n, n + 1))
    A = J @ np.swapaxes(J, 1, 2) + 1e-3 * np.eye(n)
    b = rng.normal(size=(64, n))
    want = np.linalg.solve(A, b[..., None])[..., 0]
    got = np.asarray(jax.jit(jax.vmap(spd_solve))(A, b))
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    upper_garbage = A + np.triu(rng.normal(size=(n, n)), 1)  # only the lower triangle is read
    np.testing.assert_allclose(np.asarray(jax.vmap(spd_solve)(upper_garbage, b)), want, rtol=1e-9, atol=1e-12)
    if n > 1:
        v = rng.normal(size=(n, n - 1))
        assert np.all(np.isfinite(np.asarray(spd_solve(v @ v.T, b[0]))))
    assert np.all(np.isfinite(np.asarray(spd_solve(np.zeros((n, n)), b[0]))))  # lambda = 0, J = 0


@pytest.mark.x64(False)
def test_spd_solve_in_float32_is_as_close_as_lu_on_weighted_dls_systems():
    """The planner's precision: J W^-1 J^T + 1e-4 I (the rollout's 6 x 6 with joint costs) against
    a float64 solve, as close as `jnp.linalg.solve` in float32 is, and finite."""
    rng = np.random.default_rng(0)
    J = rng.normal(size=(256, 6, 6)) * np.array([1.0, 1.0, 1.0, 0.3, 0.3, 0.3])[:, None]
    w_inv = 1.0 / np.array([10.0, 1.0, 1.0, 0.5, 0.5, 0.5])
    A = (J * w_inv) @ np.swapaxes(J, 1, 2) + 1e-4 * np.eye(6)
    b = rng.normal(size=(256, 6))
    want = np.linalg.solve(A, b[..., None])[..., 0]
    A32, b32 = jnp.asarray(A, jnp.float32), jnp.asarray(b, jnp.float32)
    got = np.asarray(jax.jit(jax.vmap(spd_solve))(A32, b32), np.float64)
    lu = np.asarray(jax.jit(jax.vmap(jnp.linalg.solve))(A32, b32), np.float64)
    err = lambda x: np.linalg.norm(x - want, axis=1) / np.linalg.norm(want, axis=1)  # noqa: E731
    assert np.all(np.isfinite(got))
    assert np.median(err(got)) < 1e-4 and np.median(err(got)) <= 3 * np.median(err(lu))


def test_ik_moves_only_the_active_joints_and_keeps_the_bounds():
    robot = joinjax.load_robot("stretch3")
    q0 = robot.home.copy()
    active = np.array([robot.joint_index(j) for j in ("joint_lift", "joint_arm", "joint_wrist_yaw")])
    lower, upper = robot.lower.copy(), robot.upper.copy()
    lower[active[0]], upper[active[0]] = 0.5, 0.55  # a tight lift window
    p_target = np.asarray(robot.fk(q0, "link_grasp_center")[0]) + np.array([0.0, -0.1, 0.3])
    r = ik_one(robot, "link_grasp_center", active, jnp.asarray(q0), jnp.asarray(p_target), None,
               IKConfig(iterations=20, rot_weight=0.0), lower=lower, upper=upper)  # fmt: skip
    moved = np.flatnonzero(np.abs(np.asarray(r.q) - q0) > 0)
    assert set(moved) <= set(active.tolist())
    assert 0.5 <= float(r.q[active[0]]) <= 0.55
    assert not bool(r.converged)  # 0.3 m up is outside the lift window
    assert float(r.rot_err) < 1e-12  # position-only


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(p_target=np.zeros(2)), "p_target"),
        (dict(R_target=np.eye(2)), "R_target"),
        (dict(active=[12]), "active"),
        (dict(lower=np.zeros(3)), "lower"),
    ],
)
def test_solve_ik_shape_errors_name_the_argument(kwargs, match):
    robot = joinjax.load_robot("kinova_gen3")
    args = dict(p_target=np.zeros(3), R_target=None, q_init=robot.home) | kwargs
    with pytest.raises(ShapeError, match=match):
        solve_ik(robot, "tcp", args.pop("p_target"), args.pop("R_target"), **args)


def test_ik_config_rejects_bad_settings_by_name():
    with pytest.raises(ValueError, match="IKConfig.damping"):
        IKConfig(damping=-1.0)
    with pytest.raises(ValueError, match="IKConfig.iterations"):
        IKConfig(iterations=2.5)
    with pytest.raises(TypeError):
        solve_ik(joinjax.load_robot("kinova_gen3"), "tcp", np.zeros(3), q_init=np.zeros(7), not_a_setting=1)


@pytest.mark.parametrize("name,options,needle", [
    ("kinova_gen3", {"backend": "pinocchio"}, "backend"),
    ("kinova_gen3", {"tool_offset": "abc"}, "tool_offset"),
    ("kinova_gen3", {"tool_offset": float("nan")}, "tool_offset"),
    ("kinova_gen3", {"tool_offset": -5.0}, "tool_offset"),
    ("kinova_gen3", {"bogus": 1}, "bogus"),
    ("stretch3", {"tool_offset": 0.1}, "tool_offset"),
    ("stretch3", {"joint_limits": "nope"}, "joint_limits"),
])  # fmt: skip
def test_load_options_a_robot_does_not_take_are_robot_spec_errors_naming_them(name, options, needle):
    # they escaped as bare ValueError / TypeError (numpy's "ufunc 'isfinite' not supported" for text)
    with pytest.raises(RobotSpecError, match=needle) as info:
        joinjax.load_robot(name, **options)
    assert name in str(info.value)


def test_a_robot_name_that_is_not_text_is_an_unknown_robot_error():
    from joinjax.errors import UnknownRobotError

    with pytest.raises(UnknownRobotError, match="registered robots"):
        joinjax.load_robot(["stretch3"])  # unhashable: a TypeError from the registry lookup


@pytest.mark.parametrize("q", [["a"] * 7, [[0.0] * 7, [0.0] * 6], {"joint_1": 0.0}])
def test_a_configuration_that_is_not_numbers_is_a_shape_error_naming_the_joints(q):
    # text reached JAX ("Value 'a' with dtype <U1 is not a valid JAX array type"), a TypeError
    with pytest.raises(ShapeError, match="joint_1, joint_2"):
        joinjax.load_robot("kinova_gen3").fk(q, "tcp")
