"""assets/robots/stretch3.xml against the official Stretch 3 URDF (Pinocchio), float64, no JAX.

* every site of the MJCF equals the URDF frame of the same name (positions 1e-5 m, rotations
  1e-5 rad geodesic) over random in-limit configurations, with the planar base applied to
  Pinocchio's fixed base and each telescoping joint joint_arm_l* = q_arm / 4;
* the comparison has teeth: a wrong arm mapping or a flipped joint axis is caught;
* scripts/build_robot_mjcf.py regenerates the committed XML (byte for byte up to float round-off
  in the last digit, which differs between CPUs);
* joint names, types, ranges and qpos order; collision geometry names / bitmasks / masses, and
  that the boxes enclose the URDF collision geometry (the telescoping arm for q_arm in [0, 0.52]).
"""

from __future__ import annotations

import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import stretch_urdf
import trimesh

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
XML = os.path.join(REPO, "assets", "robots", "stretch3.xml")
GENERATOR = os.path.join(REPO, "scripts", "build_robot_mjcf.py")
URDF = os.path.join(
    os.path.dirname(stretch_urdf.__file__), "SE3", "stretch_description_SE3_eoa_wrist_dw3_tool_sg3.urdf"
)

QPOS_ORDER = (
    "base_x", "base_y", "base_yaw",
    "joint_lift", "joint_arm",
    "joint_wrist_yaw", "joint_wrist_pitch", "joint_wrist_roll",
    "joint_head_pan", "joint_head_tilt",
)  # fmt: skip
ARM_JOINTS = ("joint_arm_l3", "joint_arm_l2", "joint_arm_l1", "joint_arm_l0")
REQUIRED_SITES = (
    "base_link", "link_mast", "link_lift", "link_arm_l4", "link_arm_l0",
    "link_wrist_yaw", "link_wrist_pitch", "link_wrist_roll", "link_gripper_s3_body",
    "link_grasp_center", "link_head_pan", "link_head_tilt",
    "camera_color_optical_frame", "camera_depth_optical_frame",
    "link_gripper_fingertip_left", "link_gripper_fingertip_right",
)  # fmt: skip
#: geom -> URDF links whose collision geometry it must enclose (the arm tubes are checked apart)
GEOM_LINKS = {
    "col_base": ("base_link", "link_left_wheel", "link_right_wheel", "caster_link"),
    "col_laser": ("laser",),
    "col_mast": ("link_mast",),
    "col_head": ("link_head",),
    "col_lift": ("link_lift",),
    "col_arm_outer": ("link_arm_l4",),
    "col_arm_l0": ("link_arm_l0",),
    "col_wrist_yaw": ("link_wrist_yaw",),
    "col_wrist_yaw_bottom": ("link_wrist_yaw_bottom",),
    "col_wrist_pitch": ("link_wrist_pitch",),
    "col_wrist_roll": ("link_wrist_roll",),
    "col_gripper": ("link_gripper_s3_body", "gripper_camera_link"),
    "col_finger_left": ("link_gripper_finger_left", "link_gripper_fingertip_left"),
    "col_finger_right": ("link_gripper_finger_right", "link_gripper_fingertip_right"),
    "col_head_pan": ("link_head_pan",),
    "col_head_tilt": ("link_head_tilt", "camera_link", "link_head_nav_cam"),
}
ARM_GEOMS = ("col_arm_outer", "col_arm_inner", "col_arm_l0")
ARM_TUBES = ("link_arm_l4", "link_arm_l3", "link_arm_l2", "link_arm_l1", "link_arm_l0")

POS_TOL = 1e-5  # m
ROT_TOL = 1e-5  # rad
N_SAMPLES = 256
SEED = 20240611


# ----------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def mj_model():
    return mujoco.MjModel.from_xml_path(XML)


@pytest.fixture(scope="module")
def pin_model():
    model = pin.buildModelFromUrdf(URDF)
    return model, model.createData()


@pytest.fixture(scope="module")
def urdf_limits():
    root = ET.parse(URDF).getroot()
    out = {}
    for j in root.findall("joint"):
        lim = j.find("limit")
        if lim is not None:
            out[j.get("name")] = (float(lim.get("lower")), float(lim.get("upper")))
    return out


@pytest.fixture(scope="module")
def samples(mj_model):
    """N_SAMPLES random in-limit q (plus the all-lower / all-upper corners), fixed seed."""
    rng = np.random.default_rng(SEED)
    lo = np.empty(mj_model.nq)
    hi = np.empty(mj_model.nq)
    lo[:3], hi[:3] = (-3.0, -3.0, -np.pi), (3.0, 3.0, np.pi)
    lo[3:], hi[3:] = mj_model.jnt_range[3:, 0], mj_model.jnt_range[3:, 1]
    qs = lo + rng.random((N_SAMPLES, mj_model.nq)) * (hi - lo)
    corners = np.stack([lo, hi])
    corners[:, :3] = [[0.5, -0.7, 2.0], [-1.2, 0.3, -2.5]]
    return np.concatenate([corners, qs])


# ----------------------------------------------------------------------------- helpers


def pin_q(model, q, arm_share=0.25):
    """Pinocchio q of the URDF for our q: each arm_l* = arm_share * q_arm, wheels neutral."""
    qp = pin.neutral(model)
    named = dict(zip(QPOS_ORDER[3:], q[3:]))
    for name, value in named.items():
        if name == "joint_arm":
            for a in ARM_JOINTS:
                qp[model.joints[model.getJointId(a)].idx_q] = arm_share * value
        else:
            qp[model.joints[model.getJointId(name)].idx_q] = value
    return qp


def base_pose(q):
    c, s = np.cos(q[2]), np.sin(q[2])
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array([q[0], q[1], 0.0])


def pin_frames(pin_model, q, names, arm_share=0.25):
    """World pose (R, p) of URDF frames `names` for our q."""
    model, data = pin_model
    pin.framesForwardKinematics(model, data, pin_q(model, q, arm_share))
    Rb, pb = base_pose(q)
    out = {}
    for n in names:
        M = data.oMf[model.getFrameId(n)]
        out[n] = (Rb @ M.rotation, Rb @ M.translation + pb)
    return out


def geodesic(Ra, Rb):
    """Rotation angle of Ra^T Rb, accurate near 0."""
    A = Ra.T @ Rb
    s = 0.5 * np.linalg.norm([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]])
    return float(np.arctan2(s, 0.5 * (np.trace(A) - 1.0)))


def site_errors(mj_model, pin_model, qs, arm_share=0.25):
    """(max position error, max rotation error) per site over configurations qs."""
    data = mujoco.MjData(mj_model)
    names = [mj_model.site(i).name for i in range(mj_model.nsite)]
    err = {n: [0.0, 0.0] for n in names}
    for q in qs:
        data.qpos[:] = q
        mujoco.mj_kinematics(mj_model, data)
        ref = pin_frames(pin_model, q, names, arm_share)
        for i, n in enumerate(names):
            R_ref, p_ref = ref[n]
            e = err[n]
            e[0] = max(e[0], float(np.linalg.norm(data.site_xpos[i] - p_ref)))
            e[1] = max(e[1], geodesic(R_ref, data.site_xmat[i].reshape(3, 3)))
    return err


def collision_points(link, dense=False):
    """URDF collision geometry of `link`, as points in the link frame.

    Mesh vertices (and, with dense, a grid over each mesh's bounding box in its own frame: the
    arm tubes' collision meshes are boxes) or a primitive's bounding-box corners."""
    root = ET.parse(URDF).getroot()
    el = next(e for e in root.findall("link") if e.get("name") == link)
    pts = []
    for col in el.findall("collision"):
        o = col.find("origin")
        xyz = np.array([float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()])
        rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        R = pin.rpy.rpyToMatrix(*rpy)
        g = col.find("geometry")
        if g.find("mesh") is not None:
            m = g.find("mesh")
            v = np.asarray(
                trimesh.load(os.path.join(os.path.dirname(URDF), m.get("filename")), force="mesh").vertices,
                dtype=np.float64,
            )
            if m.get("scale"):
                v = v * np.array([float(s) for s in m.get("scale").split()])
            if dense:
                lo, hi = v.min(axis=0), v.max(axis=0)
                t = [np.linspace(lo[k], hi[k], 5 if k < 2 else 81) for k in range(3)]
                v = np.concatenate([v, np.stack(np.meshgrid(*t, indexing="ij"), -1).reshape(-1, 3)])
        else:
            if g.find("box") is not None:
                h = np.array([float(s) for s in g.find("box").get("size").split()]) / 2
            else:
                h = np.full(3, float(g.find("sphere").get("radius")))
            v = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)]) * h
        pts.append(v @ R.T + xyz)
    return np.concatenate(pts)


def inside_box(mj_model, data, geom, pts, tol=1e-6):
    i = mj_model.geom(geom).id
    loc = (pts - data.geom_xpos[i]) @ data.geom_xmat[i].reshape(3, 3)
    return np.all(np.abs(loc) <= mj_model.geom_size[i] + tol, axis=1)


# ----------------------------------------------------------------------------- kinematics


def test_sites_match_pinocchio(mj_model, pin_model, samples):
    names = {mj_model.site(i).name for i in range(mj_model.nsite)}
    assert set(REQUIRED_SITES) <= names
    err = site_errors(mj_model, pin_model, samples)
    bad = {n: e for n, e in err.items() if e[0] > POS_TOL or e[1] > ROT_TOL}
    assert not bad, f"sites off the URDF frames (max pos m, max rot rad): {bad}"
    # the exactness the generator aims for (float64 composition on both sides)
    assert max(e[0] for e in err.values()) < 1e-9
    assert max(e[1] for e in err.values()) < 1e-9


def test_comparison_catches_wrong_models(mj_model, pin_model, samples):
    """The check above is not vacuous: a wrong arm mapping or a flipped axis fails it."""
    err = site_errors(mj_model, pin_model, samples[:20], arm_share=1.0)
    assert err["link_grasp_center"][0] > 100 * POS_TOL
    xml = open(XML, encoding="utf-8").read()
    old = '<joint name="joint_wrist_pitch" type="hinge" axis="0 0 -1"'
    assert old in xml
    bad_model = mujoco.MjModel.from_xml_string(xml.replace(old, old.replace("0 0 -1", "0 0 1")))
    err = site_errors(bad_model, pin_model, samples[:20])
    assert err["link_grasp_center"][0] > 100 * POS_TOL
    assert err["link_grasp_center"][1] > 100 * ROT_TOL
    assert err["camera_color_optical_frame"][0] < 1e-9  # head branch untouched


def test_facts_arm_and_lift_axes(mj_model):
    """The arm extends along base_link -y, the lift along +z (to the URDF's 1.5708 roundings)."""
    data = mujoco.MjData(mj_model)

    def site(name, q):
        data.qpos[:] = q
        mujoco.mj_kinematics(mj_model, data)
        return data.site_xpos[mj_model.site(name).id].copy()

    q0 = np.zeros(mj_model.nq)
    q = q0.copy()
    q[4] = 0.5
    np.testing.assert_allclose((site("link_arm_l0", q) - site("link_arm_l0", q0)) / 0.5, [0, -1, 0], atol=1e-5)
    q = q0.copy()
    q[3] = 0.5
    np.testing.assert_allclose((site("link_lift", q) - site("link_lift", q0)) / 0.5, [0, 0, 1], atol=1e-5)


# ----------------------------------------------------------------------------- model structure


def test_generator_is_deterministic(tmp_path, mjcf_diff):
    out = tmp_path / "stretch3.xml"
    subprocess.run([sys.executable, GENERATOR, "stretch3", str(out)], check=True, capture_output=True, cwd=tmp_path)
    with open(XML, encoding="utf-8") as f:
        committed = f.read()
    diff = mjcf_diff(out.read_text(encoding="utf-8"), committed)
    assert not diff, "assets/robots/stretch3.xml is stale: rerun the generator\n" + "\n".join(diff[:5])


def test_joints_names_ranges_order(mj_model, urdf_limits):
    m = mj_model
    assert m.nq == m.nv == m.njnt == len(QPOS_ORDER)
    assert tuple(m.joint(i).name for i in range(m.njnt)) == QPOS_ORDER
    assert list(m.jnt_qposadr) == list(range(10))
    slide, hinge = int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE)
    types = dict(base_x=slide, base_y=slide, base_yaw=hinge, joint_lift=slide, joint_arm=slide)
    for i, name in enumerate(QPOS_ORDER):
        assert m.jnt_type[i] == types.get(name, hinge), name
        np.testing.assert_array_equal(m.jnt_pos[i], 0.0)
    np.testing.assert_array_equal(m.qpos0, 0.0)  # no ref attributes
    # base: world-aligned axes at the base_link origin, unlimited
    assert m.body("base_link").parentid == 0
    np.testing.assert_array_equal(m.body("base_link").pos, 0.0)
    np.testing.assert_array_equal(m.body("base_link").quat, [1, 0, 0, 0])
    np.testing.assert_allclose(m.jnt_axis[:3], np.eye(3))
    assert not m.jnt_limited[:3].any()
    # the rest: URDF limits (the arm: the sum of the four telescoping joints)
    assert m.jnt_limited[3:].all()
    for i, name in enumerate(QPOS_ORDER[3:], start=3):
        if name == "joint_arm":
            want = np.sum([urdf_limits[a] for a in ARM_JOINTS], axis=0)
            np.testing.assert_allclose(want, [0.0, 0.52])
        else:
            want = urdf_limits[name]
        np.testing.assert_allclose(m.jnt_range[i], want, rtol=0, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(m.jnt_axis[5], [0, 0, -1])  # wrist yaw, URDF axis in its frame
    # the arm branch comes before the head branch
    assert m.jnt_bodyid[4] < m.jnt_bodyid[8]


def test_collision_geometry(mj_model):
    m = mj_model
    names = [m.geom(i).name for i in range(m.ngeom)]
    assert set(names) == set(GEOM_LINKS) | {"col_arm_inner"}
    assert m.nmesh == 0
    assert (m.geom_type == int(mujoco.mjtGeom.mjGEOM_BOX)).all()
    assert (m.geom_group == 3).all()
    ct, ca = m.geom_contype, m.geom_conaffinity
    for i in range(m.ngeom):
        assert (ct[i] & 1) or (ca[i] & 1), "must collide with a default world geom"
        for j in range(m.ngeom):
            assert not (ct[i] & ca[j]) and not (ct[j] & ca[i]), (names[i], names[j])
    for b in range(1, m.nbody):  # every moving body has mass and geometry
        assert m.body_mass[b] > 0.01, m.body(b).name
        assert m.body_geomnum[b] > 0, m.body(b).name
    assert 20.0 < m.body_mass[1:].sum() < 30.0  # the URDF's ~24.5 kg


def test_boxes_enclose_urdf_collision_geometry(mj_model, pin_model, samples):
    data = mujoco.MjData(mj_model)
    links = sorted({ln for v in GEOM_LINKS.values() for ln in v})
    pts = {ln: collision_points(ln) for ln in links}
    for q in samples[:32]:
        data.qpos[:] = q
        mujoco.mj_kinematics(mj_model, data)
        frames = pin_frames(pin_model, q, links)
        for geom, geom_links in GEOM_LINKS.items():
            for ln in geom_links:
                R, p = frames[ln]
                ok = inside_box(mj_model, data, geom, pts[ln] @ R.T + p)
                assert ok.all(), f"{geom} misses {(~ok).sum()} points of {ln} at q={q}"


@pytest.mark.parametrize("q_arm", np.linspace(0.0, 0.52, 27))
def test_arm_union_covers_telescoping_tubes(mj_model, pin_model, q_arm):
    data = mujoco.MjData(mj_model)
    q = np.array([0.3, -0.2, 0.7, 0.55, q_arm, 0.0, 0.0, 0.0, 0.0, 0.0])
    data.qpos[:] = q
    mujoco.mj_kinematics(mj_model, data)
    frames = pin_frames(pin_model, q, ARM_TUBES)
    for ln in ARM_TUBES:
        R, p = frames[ln]
        w = collision_points(ln, dense=True) @ R.T + p
        ok = np.zeros(len(w), bool)
        for g in ARM_GEOMS:
            ok |= inside_box(mj_model, data, g, w)
        assert ok.all(), f"{ln}: {(~ok).sum()} of {len(w)} points outside the arm boxes at q_arm={q_arm}"
