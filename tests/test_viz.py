"""joinjax.viz: a recording of a planned scene, read back with rerun's own reader (rerun.chunk).

One module-scoped plan ("pour", seed 0, the scene oracle) and one recording of it with two
executed frames; the tests check entity paths and values against the plan and against
independent references (the planner's own FK for q*, MuJoCo's kinematics for the URDF FK).
"""

from __future__ import annotations

import time
from collections import defaultdict

import mujoco
import numpy as np
import pytest

from joinjax import base_pose, grasp
from joinjax.errors import ShapeError
from joinjax.planner import plan_scene, stretch_base_transform
from joinjax.viz import ENTITY_PATHS, VizError, _stretch_urdf, log_plan

SCENE, SEED = "pour", 0
ATOL = 2e-5  # the recording stores float32


# ---------------------------------------------------------------------------- reading back
class Recording:
    """Every row of an .rrd by entity path, as (step or None for static, {component: cell})."""

    def __init__(self, path):
        from rerun.chunk import RrdReader

        self.path = path

        self.rows: dict[str, list[tuple[int | None, dict]]] = defaultdict(list)
        for chunk in RrdReader(str(path)).stream().collect().stream():
            batch = chunk.to_record_batch()
            names = [n for n in batch.schema.names if ":" in n]  # "Archetype:component" columns
            steps = batch.column("step").to_pylist() if "step" in batch.schema.names else [None] * batch.num_rows
            for i in range(batch.num_rows):
                cells = {n: batch.column(n)[i].as_py() for n in names}
                cells = {k: v for k, v in cells.items() if v is not None}
                self.rows[chunk.entity_path.lstrip("/")].append((steps[i], cells))

    @property
    def entities(self) -> set[str]:
        return set(self.rows)

    def steps(self, entity: str, component: str) -> list[int | None]:
        return sorted((s for s, c in self.rows[entity] if component in c), key=lambda s: -1 if s is None else s)

    def at(self, entity: str, component: str, step: int | None = None):
        """The latest value of ``component`` at ``step`` (static rows hold at every step)."""
        best = None
        for s, cells in self.rows.get(entity, []):
            if component not in cells or (step is not None and s is not None and s > step):
                continue
            key = -1 if s is None else s
            if best is None or key >= best[0]:
                best = (key, cells[component])
        if best is None:
            raise KeyError(f"{entity} has no {component} at step {step}")
        return best[1]

    def array(self, entity: str, component: str, step: int | None = None) -> np.ndarray:
        return np.asarray(self.at(entity, component, step), dtype=np.float64)

    def transform(self, entity: str, step: int) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.array(entity, "Transform3D:mat3x3", step)[0].reshape(3, 3).T  # column-major
        T[:3, 3] = self.array(entity, "Transform3D:translation", step)[0]
        return T


# ---------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def planned(join_planner, get_world):
    world = get_world(SCENE, SEED)
    plan = plan_scene(world, join_planner)
    return world, plan


@pytest.fixture(scope="module")
def recording(planned, tmp_path_factory):
    world, plan = planned
    path = tmp_path_factory.mktemp("viz") / "plan.rrd"
    executed = [plan.q_view, plan.q_grasp]
    t0 = time.perf_counter()
    log_plan(plan, world, path=path, executed=executed)
    print(f"\nlog_plan: {time.perf_counter() - t0:.2f} s, {path.stat().st_size / 1e6:.1f} MB")
    assert sorted(p.name for p in path.parent.iterdir()) == ["plan.rrd"]  # no temporary left
    return Recording(path)


# ---------------------------------------------------------------------------- entity paths
def test_documented_entity_paths_are_written(recording, planned):
    world, _ = planned
    assert set(ENTITY_PATHS) <= recording.entities
    for name, obj in world.objects.items():
        for part in obj.geom_ids:
            assert f"world/scene/objects/{name}/{part}" in recording.entities
    urdf = _stretch_urdf()
    for link in urdf.meshes:
        assert f"world/complement/{link}/visual" in recording.entities
    anchor_geoms = world.geoms_labelled("anchor")
    n_capsules = sum(len(recording.at(e, "Capsules3D:lengths")) for e in recording.entities
                     if e.startswith("world/anchor/") and e.endswith("/capsules"))  # fmt: skip
    assert n_capsules == len(anchor_geoms) > 0


def test_one_timeline_with_a_step_per_phase_and_executed_frame(recording, planned):
    _, plan = planned
    assert recording.steps("plan/phase", "TextDocument:text") == [0, 1, 2, 3, 4]
    assert recording.steps("world/complement/base_link", "Transform3D:translation") == [0, 1, 2, 3, 4]
    assert plan.summary() in recording.at("plan/summary", "TextDocument:text")[0]


# ---------------------------------------------------------------------------- values
def test_phase1_target_and_directions(recording, planned):
    _, plan = planned
    p = recording.array("world/phase1/target", "Points3D:positions", 0)
    np.testing.assert_allclose(p, [plan.p_world_target], atol=ATOL)
    for name, d in (("direction_linear", plan.d_world_linear), ("direction_angular", plan.d_world_angular)):
        if d is None:
            continue
        origins = recording.array(f"world/phase1/{name}", "Arrows3D:origins", 0)
        np.testing.assert_allclose(origins, [plan.p_world_target], atol=ATOL)
        v = recording.array(f"world/phase1/{name}", "Arrows3D:vectors", 0)[0]
        np.testing.assert_allclose(v / np.linalg.norm(v), d / np.linalg.norm(d), atol=1e-5)
    # the target pixel: Phase 1's on the wide view at step 0, Phase 3's on the close view at step 2
    uv0 = recording.array("world/camera/head/target", "Points2D:positions", 0)
    uv2 = recording.array("world/camera/head/target", "Points2D:positions", 2)
    np.testing.assert_allclose(uv0, [plan.extras["annotation"].uv], atol=1e-3)
    np.testing.assert_allclose(uv2, [plan.extras["refined_annotation"].uv], atol=1e-3)


def test_phase2_candidates_and_best_pose(recording, planned):
    _, plan = planned
    b = plan.extras["base"]
    cand = np.asarray(b.candidates, np.float64)
    removed = np.asarray(b.removed_by)
    pts = recording.array("world/phase2/candidates/filter", "Points3D:positions", 1)
    assert pts.shape == (len(cand), 3)
    np.testing.assert_array_equal(recording.at("world/phase2/candidates/filter", "Points3D:class_ids", 1), removed)
    # each marker sits at distance r from its candidate along the candidate's heading
    offset = pts[:, :2] - cand[:, :2]
    r = np.linalg.norm(offset, axis=-1)
    np.testing.assert_allclose(r, r[0], atol=ATOL)
    np.testing.assert_allclose(offset / r[:, None], np.stack([np.cos(cand[:, 2]), np.sin(cand[:, 2])], -1), atol=1e-3)
    # the legend: the filters' names by class id
    ctx = recording.at("world/phase2/candidates/filter", "AnnotationContext:context")[0]
    assert [c["class_description"]["info"]["label"] for c in ctx] == list(base_pose.FILTERS)
    # the score layer: the feasible candidates only, the best one in the top colour
    feasible = removed == 0
    origins = recording.array("world/phase2/candidates/score", "Arrows3D:origins", 1)
    assert len(origins) == feasible.sum() == plan.counts["phase2"]["feasible"]
    np.testing.assert_allclose(origins[:, :2], cand[feasible, :2], atol=ATOL)
    colours = recording.at("world/phase2/candidates/score", "Arrows3D:colors", 1)
    best_among_feasible = int(np.sum(feasible[: int(b.best)]))
    assert colours[best_among_feasible] == 0xFDE725FF  # the top of viridis, (253, 231, 37), opaque
    # the chosen base pose
    T = recording.transform("world/phase2/best", 1)
    np.testing.assert_allclose(T, stretch_base_transform(plan.base_pose_world), atol=ATOL)
    np.testing.assert_allclose(T[:2, 3], cand[int(b.best), :2], atol=ATOL)


def test_phase3_candidates_grasp_and_q_star(recording, planned):
    _, plan = planned
    g = plan.extras["grasp"]
    K = len(np.asarray(g.w_task))
    origins = recording.array("world/phase3/candidates/w_task", "Arrows3D:origins", 2)
    vectors = recording.array("world/phase3/candidates/w_task", "Arrows3D:vectors", 2)
    assert origins.shape == vectors.shape == (K, 3)
    T_wb = stretch_base_transform(plan.base_pose_world)
    T_wg = T_wb @ np.asarray(g.T_base_grasp, np.float64)
    np.testing.assert_allclose(origins + vectors, T_wg[:, :3, 3], atol=ATOL)  # arrows end at the grasp point
    k = int(g.best)
    np.testing.assert_allclose(vectors[k] / np.linalg.norm(vectors[k]), plan.approach_world, atol=1e-5)
    class_ids = recording.at("world/phase3/candidates/filter", "Points3D:class_ids", 2)
    np.testing.assert_array_equal(class_ids, g.removed_by)
    ctx = recording.at("world/phase3/candidates/filter", "AnnotationContext:context")[0]
    assert [c["class_description"]["info"]["label"] for c in ctx] == list(grasp.FILTERS)
    np.testing.assert_allclose(recording.transform("world/phase3/grasp", 2), plan.T_world_grasp, atol=ATOL)
    # the Stretch drawn at q*: its URDF tool frame is where the planner's FK put the grasp
    T_tool = recording.transform("world/complement/link_grasp_center", 2)
    np.testing.assert_allclose(T_tool, plan.T_world_grasp, atol=ATOL)
    np.testing.assert_allclose(recording.array("world/phase3/target", "Points3D:positions", 2),
                               [plan.p_world_target_refined], atol=ATOL)  # fmt: skip


def test_head_camera_matches_the_drawn_stretch(recording, planned):
    world, plan = planned
    K = world.observe().intrinsics
    pin = recording.array("world/camera/head", "Pinhole:image_from_camera", 0)[0].reshape(3, 3).T
    np.testing.assert_allclose(pin, [[K.fx, 0, K.cx], [0, K.fy, K.cy], [0, 0, 1]], rtol=1e-6)
    for step, q in ((0, world.q_complement), (1, plan.q_view)):
        T_cam = recording.transform("world/camera/head", step)
        np.testing.assert_allclose(T_cam, world.T_world_camera(q), atol=ATOL)
        T_head = recording.transform("world/complement/camera_color_optical_frame", step)
        np.testing.assert_allclose(T_head, T_cam, atol=ATOL)
    # the cloud: world points of the view, in front of the camera
    cloud = recording.array("world/camera/cloud", "Points3D:positions", 0)
    T = world.T_world_camera()
    z_cam = (cloud - T[:3, 3]) @ T[:3, 2]
    assert len(cloud) > 1000 and np.all(z_cam > 0)


def test_urdf_fk_matches_mujoco_bodies(planned):
    """The numpy URDF FK that places the Stretch meshes against MuJoCo's kinematics of the world."""
    world, plan = planned
    urdf = _stretch_urdf()
    m = world.model
    for q in (world.q_complement, plan.q_view, plan.q_grasp):
        poses = urdf.link_poses(q)
        d = world.set_state(mujoco.MjData(m), q_complement=q)
        n = 0
        for bid in range(m.nbody):
            name = m.body(bid).name
            if name.startswith("complement/"):
                T = poses[name.split("/", 1)[1]]
                np.testing.assert_allclose(T[:3, 3], d.xpos[bid], atol=1e-9)
                np.testing.assert_allclose(T[:3, :3], d.xmat[bid].reshape(3, 3), atol=1e-9)
                n += 1
        assert n == 8


# ---------------------------------------------------------------------------- errors
def test_uncreatable_folder_is_a_clear_error_and_leaves_no_file(planned, tmp_path):
    world, plan = planned
    blocker = tmp_path / "blocker"
    blocker.write_text("a file, not a folder")
    with pytest.raises(VizError, match="folder cannot be created"):
        log_plan(plan, world, path=blocker / "sub" / "plan.rrd")
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["blocker"]


def test_failure_while_logging_leaves_no_partial_file(planned, tmp_path, monkeypatch):
    import joinjax.viz as viz

    world, plan = planned

    def boom(self, *args):
        assert [p.suffix for p in tmp_path.iterdir()] == [".part"]  # being written under a temporary name
        raise RuntimeError("boom in phase 3")

    monkeypatch.setattr(viz._Logger, "log_phase3", boom)
    with pytest.raises(RuntimeError, match="boom"):
        log_plan(plan, world, path=tmp_path / "plan.rrd")
    assert list(tmp_path.iterdir()) == []


def test_bad_arguments(planned, tmp_path):
    import rerun as rr

    world, plan = planned
    with pytest.raises(ValueError, match=r"\.rrd"):
        log_plan(plan, world, path=tmp_path / "plan.json")
    with pytest.raises(ShapeError, match=r"executed\[1\]"):
        log_plan(plan, world, path=tmp_path / "plan.rrd", executed=[plan.q_view, np.zeros(3)])
    with pytest.raises(ValueError, match="either recording"):
        log_plan(plan, world, recording=rr.RecordingStream("joinjax_test"), path=tmp_path / "plan.rrd")
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------- blueprint
def test_blueprint_views_show_entities_the_recording_has(recording, planned):
    """Every view of the blueprint selects logged entities: renaming an entity path without the
    blueprint (or the reverse) fails here."""
    from joinjax.viz import BLUEPRINT_VIEWS

    logged = {e for e in recording.entities if e.startswith(("world", "plan"))}
    for name, queries in BLUEPRINT_VIEWS.items():
        for query in queries:
            prefix = query.removeprefix("+ ").removesuffix("/**")
            assert any(e == prefix or e.startswith(prefix + "/") for e in logged), (name, query)


def test_blueprint_is_in_the_recording(recording):
    """log_plan sends the blueprint: the .rrd holds a blueprint store whose views carry the
    names of BLUEPRINT_VIEWS, and the two phase views carry eye controls."""
    from rerun.chunk import RrdReader

    from joinjax.viz import BLUEPRINT_VIEWS

    reader = RrdReader(str(recording.path))
    (store,) = reader.blueprints()
    names, eyes = [], 0
    for chunk in reader.stream(store=store).collect().stream():
        eyes += chunk.entity_path.endswith("/EyeControls3D")
        batch = chunk.to_record_batch()
        for column in batch.schema.names:
            if column.endswith(":display_name") or column.endswith(":name"):
                names += [v[0] if isinstance(v, list) else v for v in batch.column(column).to_pylist() if v]
    assert sorted(names) == sorted(BLUEPRINT_VIEWS)
    assert eyes == 2


def test_blueprint_eyes_look_at_the_phase_targets(planned):
    from joinjax.viz import _GRASP_EYE_DISTANCE, _GRID_EYE_HEIGHT, _phase_eyes

    _, plan = planned
    (grid_eye, grid_target), (grasp_eye, grasp_target) = _phase_eyes(plan)
    np.testing.assert_allclose(grid_target[:2], plan.p_world_target[:2])
    assert grid_target[2] == 0.0 and grid_eye[2] == pytest.approx(plan.p_world_target[2] + _GRID_EYE_HEIGHT)
    np.testing.assert_allclose(grasp_target, plan.p_world_target_refined)
    offset = np.asarray(grasp_eye) - plan.p_world_target_refined
    a = plan.approach_world / np.linalg.norm(plan.approach_world)
    # behind the approach (the gripper comes from the eye's side), 0.6 m along it, raised 0.18 m
    np.testing.assert_allclose(offset, -_GRASP_EYE_DISTANCE * a + [0, 0, 0.3 * _GRASP_EYE_DISTANCE], atol=1e-9)


def test_phase2_drivable_cells_are_the_drive_filters_map(recording, planned):
    import jax.numpy as jnp

    from joinjax.free_space import drivable_at

    _, plan = planned
    free = plan.extras["free_space"]
    pts = recording.array("world/phase2/drivable", "Points3D:positions")
    assert 0 < len(pts) <= int(np.asarray(free.drivable).sum())
    # every logged point is a drivable cell of the map the drive filter read, on the floor
    assert all(bool(drivable_at(free, jnp.asarray(p[:2], jnp.float32))) for p in pts[:: max(1, len(pts) // 200)])
    np.testing.assert_allclose(pts[:, 2], 0.003, atol=ATOL)
    # and the best base pose stands in one
    assert bool(drivable_at(free, jnp.asarray(plan.base_pose_world[:2], jnp.float32)))
