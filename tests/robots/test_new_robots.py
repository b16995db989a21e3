"""The Kinova JACO2 (j2s6s200) and the PAL TIAGo against their official URDFs (example-robot-data).

* FK of every site and the Jacobian of every site (joinjax's chain backend, float64) equal
  Pinocchio's on the official URDF (<= 1e-5 m / rad, and in fact ~1e-12) at random in-limit
  configurations: a fixed base for the JACO2, for TIAGo a root joint of two world slides and a
  yaw (Pinocchio's composite PX + PY + RZ, our base_x / base_y / base_yaw), continuous joints
  as Pinocchio's (cos, sin);
* the comparison has teeth: a flipped joint axis or swapped joint values are caught;
* scripts/build_robot_mjcf.py regenerates the committed XML (up to last-digit round-off);
* joint ranges and speed limits are the URDF's; the boxes enclose the URDF collision geometry;
* the robot modules' declarative facts (joints, frames, home / stowed, gripper pivots,
  collision-geom roles) agree with the model.

Tests that read the URDFs skip (with the reason) when example-robot-data is not installed;
the rest run on the committed MJCF alone.
"""

from __future__ import annotations

import importlib.metadata
import os
import sys
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

import joinjax
from joinjax.collision import RobotSpheres
from joinjax.robots import jaco2, tiago

pytestmark = pytest.mark.x64

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
GENERATOR = os.path.join(REPO, "scripts", "build_robot_mjcf.py")
MODULES = {"jaco2": jaco2, "tiago": tiago}
ROBOTS = tuple(MODULES)
TOL = 1e-5  # m, rad
N_SAMPLES = 24


def _share_dir() -> str | None:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    return str(dist.locate_file("cmeel.prefix/share/example-robot-data"))


SHARE = _share_dir()
needs_urdf = pytest.mark.skipif(
    SHARE is None,
    reason="example-robot-data (the official JACO2 / TIAGo URDFs) is not installed: pip install 'joinjax[robots]'",
)


def urdf_path(name: str) -> str:
    return os.path.join(SHARE, MODULES[name].URDF)


# ----------------------------------------------------------------------------- Pinocchio oracle


@pytest.fixture(scope="module")
def pin_models():
    pin = pytest.importorskip("pinocchio", reason="Pinocchio (the reference extra) is the oracle")
    out = {}
    for name in ROBOTS:
        if MODULES[name].BASE:
            root = pin.JointModelComposite()
            for j in (pin.JointModelPX(), pin.JointModelPY(), pin.JointModelRZ()):
                root.addJoint(j)
            model = pin.buildModelFromUrdf(urdf_path(name), root)
        else:
            model = pin.buildModelFromUrdf(urdf_path(name))
        add_offset_sites(model, name)
        out[name] = (model, model.createData())
    return out


def add_offset_sites(model, name):
    """The sites that are no URDF frame (the generator's ``offset_sites``: TIAGo's grasp_center)
    as Pinocchio frames at their offset in the URDF frame they are defined on, that frame's
    orientation: so every site is compared with Pinocchio, these as a fixed offset of URDF FK."""
    import pinocchio as pin

    for site, frame, offset in _generator().RECIPES[name].offset_sites:
        parent = model.frames[model.getFrameId(frame)]
        placement = parent.placement * pin.SE3(np.eye(3), np.asarray(offset, np.float64))
        model.addFrame(pin.Frame(site, parent.parentJoint, model.getFrameId(frame), placement, pin.FrameType.OP_FRAME))


def pin_configuration(model, joint_names, q):
    """Pinocchio's q for ours (joints by name; the planar base is the root joint; continuous
    joints as (cos, sin); joints we freeze stay neutral) and our joints' velocity indices."""
    import pinocchio as pin

    qp = pin.neutral(model)
    idx_v = []
    for k, name in enumerate(joint_names):
        if name in ("base_x", "base_y", "base_yaw"):
            jm = model.joints[model.getJointId("root_joint")]
            off = ("base_x", "base_y", "base_yaw").index(name)
            qp[jm.idx_q + off] = q[k]
            idx_v.append(jm.idx_v + off)
            continue
        jm = model.joints[model.getJointId(name)]
        if jm.nq == 2:
            qp[jm.idx_q : jm.idx_q + 2] = np.cos(q[k]), np.sin(q[k])
        else:
            qp[jm.idx_q] = q[k]
        idx_v.append(jm.idx_v)
    return qp, np.array(idx_v)


def pin_frames(pin_model, joint_names, q, frames):
    """{frame: (p, R, J[6, nv])} from Pinocchio, J in LOCAL_WORLD_ALIGNED (linear rows first),
    columns in our joint order."""
    import pinocchio as pin

    model, data = pin_model
    qp, idx_v = pin_configuration(model, joint_names, q)
    pin.computeJointJacobians(model, data, qp)
    pin.updateFramePlacements(model, data)
    out = {}
    for f in frames:
        fid = model.getFrameId(f)
        M = data.oMf[fid]
        J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:, idx_v]
        out[f] = (M.translation.copy(), M.rotation.copy(), J)
    return out


def random_q(robot, n, seed):
    """n in-limit configurations; unlimited joints in [-pi, pi], the planar base x, y in [-2, 2] m."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    for j in ("base_x", "base_y"):
        if j in robot.joint_names:
            lo[robot.joint_index(j)], hi[robot.joint_index(j)] = -2.0, 2.0
    return rng.uniform(lo, hi, size=(n, robot.nq))


def geodesic(Ra, Rb):
    A = Ra.T @ Rb
    s = 0.5 * np.linalg.norm([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]])
    return float(np.arctan2(s, 0.5 * (np.trace(A) - 1.0)))


def mujoco_frames(m, q, frames):
    """C MuJoCo on the MJCF: {site: (p, R, J[6, nv])} (mj_jacSite: world axes at the site)."""
    d = mujoco.MjData(m)
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    out = {}
    for f in frames:
        i = m.site(f).id
        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jacp, jacr, i)
        out[f] = (d.site_xpos[i].copy(), d.site_xmat[i].reshape(3, 3).copy(), np.vstack([jacp, jacr]))
    return out


def frame_errors(ours, pin_model, joint_names, qs, frames):
    """Max (position, rotation, Jacobian) error per frame: ``ours(q, frames)`` against Pinocchio."""
    err = {f: [0.0, 0.0, 0.0] for f in frames}
    for q in qs:
        got, ref = ours(q, frames), pin_frames(pin_model, joint_names, q, frames)
        for f in frames:
            (p, R, J), (p_ref, R_ref, J_ref) = got[f], ref[f]
            e = err[f]
            e[0] = max(e[0], float(np.linalg.norm(p - p_ref)))
            e[1] = max(e[1], geodesic(R_ref, R))
            e[2] = max(e[2], float(np.abs(J - J_ref).max()))
    return err


def _assert_close(err):
    bad = {f: e for f, e in err.items() if max(e) > TOL}
    assert not bad, f"frames off the URDF (max pos m, rot rad, Jacobian): {bad}"
    assert max(max(e) for e in err.values()) < 1e-9  # float64 composition on both sides


# ----------------------------------------------------------------------------- kinematics


@needs_urdf
@pytest.mark.parametrize("name", ROBOTS)
def test_every_frame_of_the_mjcf_matches_pinocchio(name, pin_models):
    """The model: every site's pose and Jacobian (C MuJoCo on the committed MJCF) = Pinocchio's
    frame of the same name on the official URDF, at random in-limit configurations."""
    robot = joinjax.load_robot(name)
    assert set(robot.frames) == set(MODULES[name].FRAMES)
    m = robot.mj_model
    err = frame_errors(lambda q, fr: mujoco_frames(m, q, fr), pin_models[name], robot.joint_names,
                       random_q(robot, 64, seed=11), robot.frames)  # fmt: skip
    _assert_close(err)


@needs_urdf
@pytest.mark.parametrize("name", ROBOTS)
def test_joinjax_fk_and_jacobians_match_pinocchio(name, pin_models):
    """The pipeline: `Robot.fk_jacobian` (chain backend, float64) of the frames the planner uses
    (mount / base, tool, camera) = Pinocchio's, batched over random configurations."""
    mod = MODULES[name]
    robot = joinjax.load_robot(name)
    frames = tuple(f for f in (getattr(mod, "MOUNT_FRAME", None), getattr(mod, "BASE_FRAME", None),
                               mod.TOOL_FRAME, mod.CAMERA_FRAME) if f is not None)  # fmt: skip
    qs = random_q(robot, N_SAMPLES, seed=14)
    batched = {f: tuple(map(np.asarray, robot.fk_jacobian(qs, f))) for f in frames}
    index = {tuple(q): i for i, q in enumerate(qs)}

    def ours(q, fr):
        i = index[tuple(q)]
        return {f: tuple(a[i] for a in batched[f]) for f in fr}

    _assert_close(frame_errors(ours, pin_models[name], robot.joint_names, qs, frames))


@needs_urdf
@pytest.mark.parametrize("name", ROBOTS)
def test_comparison_catches_wrong_models(name, pin_models):
    """Not vacuous: swapped joint values, or a model with one arm axis flipped, fail it."""
    robot = joinjax.load_robot(name)
    tool = robot.tool_frame
    qs = random_q(robot, 6, seed=12)
    m = robot.mj_model
    names = list(robot.joint_names)
    arm = [names[i] for i in MODULES[name].ARM]
    a, b = names.index(arm[1]), names.index(arm[2])
    names[a], names[b] = names[b], names[a]
    err = frame_errors(lambda q, fr: mujoco_frames(m, q, fr), pin_models[name], tuple(names), qs, [tool])
    assert err[tool][0] > 100 * TOL

    spec = mujoco.MjSpec.from_file(str(joinjax.robots.assets_dir() / "robots" / f"{name}.xml"))
    spec.joint(arm[1]).axis = -np.asarray(spec.joint(arm[1]).axis)
    wrong = spec.compile()
    err = frame_errors(lambda q, fr: mujoco_frames(wrong, q, fr), pin_models[name], robot.joint_names, qs, [tool])
    assert err[tool][0] > 100 * TOL and err[tool][1] > 100 * TOL


@needs_urdf
@pytest.mark.parametrize("name", ROBOTS)
def test_joint_ranges_and_speed_limits_are_the_urdfs(name):
    robot = joinjax.load_robot(name)
    root = ET.parse(urdf_path(name)).getroot()
    urdf = {j.get("name"): j for j in root.findall("joint")}
    for k, jn in enumerate(robot.joint_names):
        if jn.startswith("base_"):
            assert not np.isfinite(robot.lower[k]) and not np.isfinite(robot.upper[k]), jn
            continue
        el = urdf[jn]
        lim = el.find("limit")
        if el.get("type") == "continuous":
            assert robot.lower[k] == -np.inf and robot.upper[k] == np.inf, jn
        else:
            np.testing.assert_allclose([robot.lower[k], robot.upper[k]], [float(lim.get("lower")), float(lim.get("upper"))], atol=1e-12, err_msg=jn)
        np.testing.assert_allclose(robot.velocity_limit[k], float(lim.get("velocity")), rtol=1e-6, err_msg=jn)


@needs_urdf
def test_jaco2_finger_pivots_are_the_urdfs(pin_models):
    """`jaco2.GRIPPER`: the finger joints' origins in the tool frame and their axes (finger 2 =
    left = +y closes about -z, finger 1 about +z), from Pinocchio's frames of the URDF."""
    import pinocchio as pin

    model, data = pin_models["jaco2"]
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    T_w_tool = data.oMf[model.getFrameId(jaco2.TOOL_FRAME)]
    g = jaco2.GRIPPER
    for pivot, finger, axis_sign in zip(g.finger_pivots, ("j2s6s200_link_finger_2", "j2s6s200_link_finger_1"), (-1.0, 1.0)):
        M = T_w_tool.actInv(data.oMf[model.getFrameId(finger)])  # the fixed finger joint's frame = its child link's
        np.testing.assert_allclose(M.translation, pivot, atol=1e-5)
        np.testing.assert_allclose(M.rotation[:, 2], axis_sign * np.asarray(g.pivot_axis), atol=1e-9)
    assert g.finger_pivots[0][1] > 0 > g.finger_pivots[1][1]


# ----------------------------------------------------------------------------- generated MJCF


def _generator():
    """scripts/build_robot_mjcf.py as a module (in-process: no interpreter start per robot)."""
    import importlib.util

    if "build_robot_mjcf" not in sys.modules:
        spec = importlib.util.spec_from_file_location("build_robot_mjcf", GENERATOR)
        module = importlib.util.module_from_spec(spec)
        sys.modules["build_robot_mjcf"] = module  # dataclasses look their module up there
        spec.loader.exec_module(module)
    return sys.modules["build_robot_mjcf"]


@needs_urdf
@pytest.mark.parametrize("name", ROBOTS)
def test_generator_reproduces_the_committed_mjcf(name, mjcf_diff):
    recipes = _generator()
    committed = (joinjax.robots.assets_dir() / "robots" / f"{name}.xml").read_text(encoding="utf-8")
    diff = mjcf_diff(recipes.generate(recipes.RECIPES[name]), committed)
    assert not diff, f"assets/robots/{name}.xml is stale: rerun scripts/build_robot_mjcf.py {name}\n" + "\n".join(diff[:5])


def _collision_points(name, link):
    """The URDF collision geometry of ``link`` (``link#k``: its k-th element) as points in the
    link frame: mesh vertices (trimesh) or a primitive's bounding-box corners."""
    import pinocchio as pin
    import trimesh

    link, _, index = link.partition("#")
    el = next(e for e in ET.parse(urdf_path(name)).getroot().findall("link") if e.get("name") == link)
    cols = el.findall("collision")
    cols = [cols[int(index)]] if index else cols
    corners = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)], float)
    pts = []
    for col in cols:
        o = col.find("origin")
        xyz = np.array([float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()])
        R = pin.rpy.rpyToMatrix(*[float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()])
        g = col.find("geometry")[0]
        if g.tag == "mesh":
            fn = g.get("filename").replace("package://example-robot-data/", "")
            v = np.asarray(trimesh.load(os.path.join(SHARE, fn), force="mesh").vertices, float)
        elif g.tag == "box":
            v = corners * np.array([float(s) for s in g.get("size").split()]) / 2
        elif g.tag == "sphere":
            v = corners * float(g.get("radius"))
        else:  # cylinder about z
            v = corners * np.array([float(g.get("radius"))] * 2 + [float(g.get("length")) / 2])
        pts.append(v @ R.T + xyz)
    return np.concatenate(pts)


@needs_urdf
@pytest.mark.parametrize("name", ROBOTS)
def test_boxes_enclose_urdf_collision_geometry(name, pin_models):
    pytest.importorskip("trimesh")
    RECIPES = _generator().RECIPES  # the recipe names the links each box must hold
    robot = joinjax.load_robot(name)
    m = robot.mj_model
    data = mujoco.MjData(m)
    geom_links = dict(RECIPES[name].geoms)
    pts = {ln: _collision_points(name, ln) for links in geom_links.values() for ln in links}
    frames = sorted({ln.split("#")[0] for ln in pts})
    for q in random_q(robot, 4, seed=13):
        data.qpos[:] = q
        mujoco.mj_kinematics(m, data)
        ref = pin_frames(pin_models[name], robot.joint_names, q, frames)
        for geom, links in geom_links.items():
            i = m.geom(geom).id
            for ln in links:
                p, R, _ = ref[ln.split("#")[0]]
                loc = (pts[ln] @ R.T + p - data.geom_xpos[i]) @ data.geom_xmat[i].reshape(3, 3)
                outside = np.any(np.abs(loc) > m.geom_size[i] + 1e-6, axis=1)
                assert not outside.any(), f"{geom} misses {outside.sum()} points of {ln}"


# ----------------------------------------------------------------------------- module facts (no URDF needed)


@pytest.mark.parametrize("name", ROBOTS)
def test_module_facts_match_the_model(name):
    mod = MODULES[name]
    robot = joinjax.load_robot(name)
    assert robot.joint_names == mod.JOINTS
    assert robot.tool_frame == mod.TOOL_FRAME and robot.tool_frame in robot.frames
    assert mod.CAMERA_FRAME is None or mod.CAMERA_FRAME in robot.frames
    assert tuple(robot.joint_names[i] for i in mod.BASE) == (("base_x", "base_y", "base_yaw") if mod.BASE else ())
    assert sorted(mod.BASE + mod.ARM + getattr(mod, "HEAD", ())) == list(range(robot.nq))
    for attr in dir(mod):  # every joint set names model joints, every frame is a site
        value = getattr(mod, attr)
        if attr.endswith("_JOINTS") or attr in ("STOW", "TASK_JOINT_COST"):
            assert set(value) <= set(robot.joint_names), attr
        elif attr.endswith("_FRAME") and value is not None:
            assert value in robot.frames, attr
    for config in mod.SPEC.named_configurations.values():
        assert bool(robot.within_limits(np.asarray(config)))
    # collision-geom roles: every group-3 box has a role; each role gives spheres on the model
    m = robot.mj_model
    boxes = {m.geom(g).name for g in range(m.ngeom) if m.geom_group[g] == 3}
    roles = mod.COLLISION_GEOMS
    assert set().union(*roles.values()) == boxes
    for geoms in roles.values():
        spheres = RobotSpheres.from_model(m, geoms)
        assert len(spheres.radius) >= len(geoms) and np.all(spheres.radius > 0)
    # the gripper: boxes on the tool frame's body
    site_body = int(m.site(mod.GRIPPER.frame).bodyid[0])
    for g in mod.GRIPPER.geoms:
        assert int(m.geom(g).bodyid[0]) == site_body and int(m.geom(g).type[0]) == int(mujoco.mjtGeom.mjGEOM_BOX), g


def _sites(m, q, *names):
    d = mujoco.MjData(m)
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    return [(d.site_xpos[m.site(n).id].copy(), d.site_xmat[m.site(n).id].reshape(3, 3).copy()) for n in names], d


def test_jaco2_stowed_is_folded_over_the_base():
    m = joinjax.load_robot("jaco2").mj_model
    ((p, _), (p_base, _)), d = _sites(m, jaco2.STOWED, jaco2.TOOL_FRAME, jaco2.MOUNT_FRAME)
    assert np.linalg.norm((p - p_base)[:2]) < 0.1 and 0.25 < p[2] - p_base[2] < 0.45
    assert np.all(d.xpos[1:, 2] >= p_base[2] - 1e-9)  # every link above the mounting plane
    ((p_home, _),), _ = _sites(m, jaco2.HOME, jaco2.TOOL_FRAME)
    assert np.linalg.norm(p_home - p_base) > 0.5  # home reaches out, stowed folds in


def test_tiago_stow_tucks_the_hand_over_the_base():
    from joinjax.robots.description import with_joints

    m = joinjax.load_robot("tiago").mj_model
    q = with_joints(np.array([0.7, -0.3, 1.1, 0.2, 1.0, 0.5, -1.0, 0.5, 0.3, -0.5, 0.4, 0.2, -0.2]), tiago.JOINTS, tiago.STOW)
    np.testing.assert_array_equal(q[:4], [0.7, -0.3, 1.1, 0.2])  # base and torso untouched
    np.testing.assert_array_equal(q[-2:], [0.2, -0.2])  # head untouched
    ((p, _), (p_base, _)), _ = _sites(m, q, tiago.TOOL_FRAME, tiago.BASE_FRAME)
    assert np.linalg.norm((p - p_base)[:2]) < 0.3 and p[2] > 0.5
    # the head camera at home: above the base, optical z looking forward and down
    ((p_cam, R_cam),), d = _sites(m, tiago.HOME, tiago.CAMERA_FRAME)
    assert p_cam[2] > 1.0 and R_cam[0, 2] > 0.7 and R_cam[2, 2] < 0.0
    # it sits inside a "head" geom (which depth rendering must therefore leave out)
    inside = [np.all(np.abs((p_cam - d.geom_xpos[i]) @ d.geom_xmat[i].reshape(3, 3)) <= m.geom_size[i])
              for i in (m.geom(g).id for g in tiago.COLLISION_GEOMS["head"])]  # fmt: skip
    assert any(inside)


@pytest.mark.parametrize("name", ROBOTS)
def test_new_robots_take_no_load_options(name):
    with pytest.raises(TypeError, match="no load options"):
        joinjax.load_robot(name, tool_offset=0.1)


def _box_clearance(d, m, geom, p):
    """Distance from the world point ``p`` to the MJCF box ``geom`` (0 inside), and ``p`` in
    the box's coordinates."""
    g = m.geom(geom).id
    loc = (p - d.geom_xpos[g]) @ d.geom_xmat[g].reshape(3, 3)
    return float(np.linalg.norm(np.maximum(np.abs(loc) - m.geom_size[g], 0.0))), loc


def _box_corners(d, m, geom):
    g = m.geom(geom).id
    signs = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)], float)
    return d.geom_xpos[g] + (signs * m.geom_size[g]) @ d.geom_xmat[g].reshape(3, 3).T


def test_tiago_grasp_center_is_in_front_of_the_palm_between_thumb_and_fingers():
    """Regression (issue 16: Phase 3 removed every TIAGo candidate by gripper_collision, the tool
    frame hand_grasping_frame lying inside col_palm). From the MJCF's boxes at a random
    configuration: the tool frame (grasp_center) clears every hand box by more than Phase 3's
    collision margin; it is in front of a face of col_palm (outside it along one box axis only:
    the palm normal) with col_thumb and col_fingers wholly behind it along that normal (they
    close toward it); along the fingers (the frame's x) it lies between the thumb's and the
    fingers' box centres. hand_grasping_frame fails the first check (the test has teeth)."""
    from joinjax.grasp import GraspConfig

    robot = joinjax.load_robot("tiago")
    m = robot.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = random_q(robot, 1, seed=21)[0]
    mujoco.mj_kinematics(m, d)
    margin = GraspConfig().collision_margin
    palm, (thumb, fingers) = tiago.GRIPPER.palm[0], tiago.GRIPPER.fingers
    site = m.site(tiago.TOOL_FRAME).id
    p, R = d.site_xpos[site], d.site_xmat[site].reshape(3, 3)
    for g in tiago.GRIPPER.geoms:
        assert _box_clearance(d, m, g, p)[0] > margin, g
    assert _box_clearance(d, m, palm, d.site_xpos[m.site(tiago.GRASPING_FRAME).id])[0] == 0.0
    _, loc = _box_clearance(d, m, palm, p)
    outside = np.abs(loc) > m.geom_size[m.geom(palm).id]
    assert outside.sum() == 1
    k = int(np.argmax(outside))
    normal = np.sign(loc[k]) * d.geom_xmat[m.geom(palm).id].reshape(3, 3)[:, k]  # the palm face's, toward p
    for g in (thumb, fingers):
        assert np.max((_box_corners(d, m, g) - p) @ normal) < -margin, g
    x = R[:, 0]
    c_thumb, c_fingers = (d.geom_xpos[m.geom(g).id] for g in (thumb, fingers))
    assert c_thumb @ x < p @ x < c_fingers @ x
