"""Phase 2 (base pose) in numpy + Pinocchio, one candidate at a time: the test oracle and the
benchmark peer of `joinjax.base_pose`.

The same grid, seeds, filters, iteration counts, tolerances and scores as the JAX kernel
(`joinjax.base_pose._evaluate_candidate`), written the way the paper's implementation was: a
Python loop over candidates, Pinocchio for every kinematic query, the MJCF's collision boxes
(exact, `joinjax.reference.collision`) for the collision filters. Per candidate (x, y, theta):

0. seed: q0 = q_nominal with the base at the pose; with ``analytic_seed`` the closed-form reach
   (lift, arm, wrist yaw) and look-at (pan, tilt) of `joinjax.robots.stretch3`, re-derived here
   from Pinocchio FK (``ReachGeometry`` fitted the same way);
1. footprint: the base / mast / head boxes of the MJCF at q0 against the body obstacles
   (``problem.obstacles``, `joinjax.base_pose.BODY_GROUPS`), exact signed distance d > margin;
2. reach: ``ik_iterations`` damped least-squares steps on link_grasp_center's position over
   lift, arm, wrist yaw (lambda = 1e-2 ||e||^2 + cfg.ik_damping_floor, unit step, clipped to limits),
   converged when ||e|| <= reach_tol;
3. arm: the lift / arm / wrist-yaw boxes at the reach configuration against the body obstacles;
4. visibility: ``head_iterations`` Gauss-Newton steps aiming the camera's +z at p*
   (e = z x u, plus x_cam when looking away; damping 1e-4), p* inside the image margins
   (``problem.camera``) and the depth range, line of sight clear of ``problem.world`` but the
   target;
5. drive: the pose's cell of ``problem.free_space`` (the map is an INPUT, built once per scene
   by `joinjax.free_space`; what is checked here is the lookup: cell index floor((p - origin) /
   resolution), inside the map and drivable; `tests/test_free_space.py` checks the map itself
   against closed forms);

scores S_d, S_o,ee (wrist point at the reach configuration), S_o,base and S = w . (S_d, S_oee,
S_obase) for every candidate; ``removed_by`` the first failing filter. The optax refinement
(``refine``) is not mirrored: the reference ranks the grid.

The planner checks spheres that cover these boxes, so its d_footprint / d_arm are up to a few
cm below the exact ones returned here (never above): see tests/reference/test_reference_agreement.py.

Also returned per candidate: ``threshold_gap``, how close the deciding quantities came to
their thresholds (metres, or pixels for the image bounds; 0 when the line-of-sight test flips
within +-``eps`` of margin), so a test can tell a genuine disagreement from a knife edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from joinjax.base_pose import BasePoseConfig
from joinjax.reference import scores
from joinjax.reference.collision import CoalWorld, MjRobot, NumpyWorld, segment_world_hit
from joinjax.reference.kinematics import PinocchioStretch, load_stretch
from joinjax.robots import assets_dir, stretch3
from joinjax.robots.stretch3 import CAMERA_FRAME, HEAD_JOINTS, REACH_JOINTS, WRIST_FRAME
from joinjax.robots.stretch3 import TOOL_FRAME as GRASP_FRAME

#: codes of ``removed_by`` (0 = feasible), in the order the filters run: the planner's
#: `joinjax.base_pose.FILTERS`, written out (the results are compared code by code; the
#: agreement test checks the names match)
FILTERS = ("feasible", "collision", "reach", "arm_collision", "visibility", "drive")

_I3 = np.eye(3)


def _cross(a, b) -> np.ndarray:
    """a x b of two 3-vectors (np.cross's generality costs ~10 us a call)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


# ----------------------------------------------------------------------------- grid and seeds
def candidate_grid(p_world_target, T_world_anchor, cfg: BasePoseConfig, indices=None) -> np.ndarray:
    """[n_xy^2 n_headings, 3] (x, y, theta): the grid of `joinjax.base_pose.candidate_grid`
    (only the rows ``indices`` if given: k = (i_x n_xy + i_y) n_headings + i_theta)."""
    psi = np.arctan2(T_world_anchor[1, 0], T_world_anchor[0, 0])
    offsets = np.linspace(-cfg.extent, cfg.extent, cfg.n_xy)
    headings = -np.pi + 2 * np.pi * np.arange(cfg.n_headings) / cfg.n_headings
    if indices is None:
        gx, gy, gt = (a.ravel() for a in np.meshgrid(offsets, offsets, headings, indexing="ij"))
    else:
        k = np.asarray(indices)
        ixy, it = np.divmod(k, cfg.n_headings)
        ix, iy = np.divmod(ixy, cfg.n_xy)
        gx, gy, gt = offsets[ix], offsets[iy], headings[it]
    c, s = np.cos(psi), np.sin(psi)
    x = p_world_target[0] + c * gx - s * gy
    y = p_world_target[1] + s * gx + c * gy
    theta = np.mod(gt + psi + np.pi, 2 * np.pi) - np.pi
    return np.stack([x, y, theta], axis=-1)


@dataclass(frozen=True)
class ReachSeed:
    """The constants of the closed-form reach / look-at seeds (`stretch3.reach_seed`)."""

    c: np.ndarray
    r0: np.ndarray
    r90: np.ndarray
    m: np.ndarray
    A: float
    B: float
    E_pinv: np.ndarray
    p_head: np.ndarray

    @staticmethod
    def fit(pin_robot: PinocchioStretch) -> "ReachSeed":
        """p(lift, arm, yaw) = c + lift e_lift + arm e_arm + cos(yaw) r0 + sin(yaw) r90, read off
        Pinocchio FK exactly as `stretch3.reach_geometry` reads it off the chain evaluator."""
        grasp = pin_robot.frame_id(GRASP_FRAME)
        i_lift, i_arm, i_yaw = (stretch3.JOINTS.index(j) for j in REACH_JOINTS)

        def p(lift=0.0, arm=0.0, yaw=0.0):
            q = np.zeros(pin_robot.nq)
            q[[i_lift, i_arm, i_yaw]] = lift, arm, yaw
            return pin_robot.fk(q, grasp)[0].copy()

        p0 = p()
        c = 0.5 * (p0 + p(yaw=np.pi))
        e_lift, e_arm = p(lift=1.0) - p0, (p(arm=0.5) - p0) / 0.5
        r0, r90 = p0 - c, p(yaw=np.pi / 2) - c
        p_head = pin_robot.fk(np.zeros(pin_robot.nq), pin_robot.frame_id("link_head_tilt"))[0].copy()
        n = np.cross(r0, r90)
        n = n / np.linalg.norm(n)
        m = np.cross(n, e_arm)
        m = m / np.linalg.norm(m)
        E = np.stack([e_lift, e_arm], axis=1)
        return ReachSeed(c, r0, r90, m, float(r0 @ m), float(r90 @ m), np.linalg.pinv(E), p_head)

    def reach(self, p_base_target, lower, upper) -> np.ndarray:
        """(lift, arm, yaw): A cos(yaw) + B sin(yaw) = C along m, two branches, the one nearer
        the limits kept, lift / arm by least squares, clipped (``lower`` / ``upper`` of the three)."""
        w = p_base_target - self.c
        C = float(w @ self.m)
        phi = np.arctan2(self.B, self.A)
        half = np.arccos(np.clip(C / np.hypot(self.A, self.B), -1.0, 1.0))

        def branch(yaw):
            if yaw < lower[2]:
                yaw = yaw + 2 * np.pi
            if yaw > upper[2]:
                yaw = yaw - 2 * np.pi
            rest = w - np.cos(yaw) * self.r0 - np.sin(yaw) * self.r90
            lift, arm = self.E_pinv @ rest
            x = np.array([lift, arm, yaw])
            return x, float(np.sum(np.maximum(lower - x, 0.0) + np.maximum(x - upper, 0.0)))

        x1, v1 = branch(phi + half)
        x2, v2 = branch(phi - half)
        return np.clip(x1 if v1 <= v2 else x2, lower, upper)

    def look_at(self, p_base_target) -> tuple[float, float]:
        d = p_base_target - self.p_head
        return float(np.arctan2(d[1], d[0])), float(np.arctan2(d[2], np.sqrt(d[0] ** 2 + d[1] ** 2 + 1e-12)))


# ----------------------------------------------------------------------------- the robot
class ReferenceStretch:
    """Everything static the per-candidate loop needs: the Pinocchio model (kinematics), the
    MJCF's collision geoms in MuJoCo (footprint and arm, `joinjax.reference.collision`), seeds."""

    def __init__(self, mjcf_path=None):
        path = str(mjcf_path or assets_dir() / "robots" / "stretch3.xml")
        self.pin = load_stretch(path) if mjcf_path is None else PinocchioStretch(path)
        self.mj = MjRobot(path, stretch3.JOINTS)
        self.footprint = self.mj.geoms(self.mj.footprint_geoms)
        self.arm = self.mj.geoms(self.mj.arm_geoms)
        self.reach_active = np.array([stretch3.JOINTS.index(j) for j in REACH_JOINTS])
        self.head_active = np.array([stretch3.JOINTS.index(j) for j in HEAD_JOINTS])
        self.seed = ReachSeed.fit(self.pin)
        self.grasp_fid = self.pin.frame_id(GRASP_FRAME)
        self.wrist_fid = self.pin.frame_id(WRIST_FRAME)
        self.camera_fid = self.pin.frame_id(CAMERA_FRAME)
        self.lower, self.upper = self.pin.lower, self.pin.upper


# ----------------------------------------------------------------------------- result
@dataclass(frozen=True)
class ReferenceBasePoseResult:
    """Per-candidate arrays (the fields of `joinjax.base_pose.BasePoseResult`, plus the raw S,
    the clearances and ``threshold_gap``); ``best`` indexes ``candidates``."""

    candidates: np.ndarray
    score: np.ndarray  # -inf where infeasible
    raw_score: np.ndarray  # S for every candidate
    s_d: np.ndarray
    s_oee: np.ndarray
    s_obase: np.ndarray
    removed_by: np.ndarray
    q_reach: np.ndarray
    reach_err: np.ndarray
    d_footprint: np.ndarray
    d_arm: np.ndarray
    threshold_gap: np.ndarray
    best: int
    feasible_count: int

    def counts(self) -> dict[str, int]:
        return {name: int(np.sum(self.removed_by == i)) for i, name in enumerate(FILTERS)}


# ----------------------------------------------------------------------------- the loop
class ReferenceBasePose:
    """``ReferenceBasePose(cfg)(problem)``: Phase 2 over the grid (or given poses), in a loop.

    ``problem`` is a `joinjax.base_pose.BasePoseProblem` (any array type; read as float64).
    ``short_circuit``: stop a candidate at its first failing filter, the way a sequential
    implementation would (its later scores are then NaN); the default evaluates everything,
    the same work as the JAX kernel. ``jacobian_noise``: Gaussian noise (absolute) added to
    every Jacobian the iterations use, to measure how much a candidate's result depends on
    the last bits of the kinematics (its conditioning). ``diagnostics``: also compute
    ``threshold_gap`` (two extra line-of-sight tests per candidate; off for benchmarking).
    """

    def __init__(self, cfg: BasePoseConfig = BasePoseConfig(), robot: ReferenceStretch | None = None,
                 short_circuit: bool = False, eps: float = 1e-6, jacobian_noise: float = 0.0,
                 seed: int = 0, diagnostics: bool = True):  # fmt: skip
        self.cfg = cfg
        self.dls_floor = cfg.ik_damping_floor  # the constant of the reach IK's damping
        self.robot = robot or ReferenceStretch()
        self.short_circuit = short_circuit
        self.eps = eps
        self.jacobian_noise = jacobian_noise
        self.diagnostics = diagnostics
        self._rng = np.random.default_rng(seed)

    def __call__(self, problem, poses=None) -> ReferenceBasePoseResult:
        f = lambda a: np.asarray(a, np.float64)  # noqa: E731
        p_target, p_anchor_ee, T_anchor = f(problem.p_world_target), f(problem.p_world_anchor_ee), f(problem.T_world_anchor)
        weights, q_nominal = f(problem.weights), f(problem.q_nominal)
        obstacles = CoalWorld(NumpyWorld.from_world(problem.obstacles))
        worlds = (obstacles, NumpyWorld.from_world(problem.world).without_groups("target"))
        camera = tuple(float(c) for c in np.asarray(problem.camera))
        self._free = (np.asarray(problem.free_space.drivable, bool), f(problem.free_space.origin),
                      float(np.asarray(problem.free_space.resolution)))  # fmt: skip
        poses = candidate_grid(p_target, T_anchor, self.cfg) if poses is None else f(poses).reshape(-1, 3)
        rows = [self.evaluate(pose, p_target, p_anchor_ee, T_anchor, weights, q_nominal, worlds, camera) for pose in poses]
        cols = [np.array(c) for c in zip(*rows)]
        raw, s_d, s_oee, s_obase, removed, q_view, err, d_foot, d_arm, gap = cols
        feasible = removed == 0
        score = np.where(feasible, raw, -np.inf)
        return ReferenceBasePoseResult(
            candidates=poses, score=score, raw_score=raw, s_d=s_d, s_oee=s_oee, s_obase=s_obase,
            removed_by=removed.astype(np.int32), q_reach=q_view, reach_err=err, d_footprint=d_foot, d_arm=d_arm,
            threshold_gap=gap, best=int(np.argmax(score)), feasible_count=int(feasible.sum()),
        )  # fmt: skip

    def evaluate(self, pose, p_target, p_anchor_ee, T_anchor, weights, q_nominal, worlds, camera):
        """(S, S_d, S_oee, S_obase, removed_by, q_view, reach_err, d_foot, d_arm, gap) of one pose."""
        cfg, rb, pr = self.cfg, self.robot, self.robot.pin
        obstacles, world_sight = worlds
        nan = float("nan")
        gaps = []
        p_base = np.array([pose[0], pose[1], 0.0])
        q0 = q_nominal.copy()
        q0[:3] = pose
        if cfg.analytic_seed:
            c, s = np.cos(pose[2]), np.sin(pose[2])
            d = p_target - p_base
            p_base_target = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])
            ra = rb.reach_active
            q0[ra] = rb.seed.reach(p_base_target, rb.lower[ra], rb.upper[ra])
            ha = rb.head_active
            q0[ha] = np.clip(rb.seed.look_at(p_base_target), rb.lower[ha], rb.upper[ha])

        # 1. footprint
        d_foot = rb.footprint.distance(q0, obstacles)
        gaps.append(abs(d_foot - cfg.margin))
        removed = 0 if d_foot > cfg.margin else 1
        if removed and self.short_circuit:
            return (nan, nan, nan, nan, removed, q0, nan, d_foot, nan, min(gaps))

        # 2. reach: position DLS (damping 1e-2, unit step, clipped)
        q = np.clip(q0, rb.lower, rb.upper)
        ra = rb.reach_active
        for _ in range(cfg.ik_iterations):
            p, _, J = pr.fk_jacobian(q, rb.grasp_fid)
            if self.jacobian_noise:
                J = J + self.jacobian_noise * self._rng.standard_normal(J.shape)
            e = p_target - p
            Ja = J[:3, ra]
            lam = 1e-2 * (e @ e) + self.dls_floor
            q[ra] += Ja.T @ np.linalg.solve(Ja @ Ja.T + lam * _I3, e)
            q = np.clip(q, rb.lower, rb.upper)
        e = p_target - pr.fk(q, rb.grasp_fid)[0]
        reach_err = float(np.sqrt(e @ e + 1e-30))
        q_reach = q
        if not removed:
            gaps.append(abs(reach_err - cfg.reach_tol))
            removed = 0 if reach_err <= cfg.reach_tol else 2
        if removed and self.short_circuit:
            return (nan, nan, nan, nan, removed, q_reach, reach_err, d_foot, nan, min(gaps))

        # 3. arm at the reach configuration, objects left out
        d_arm = rb.arm.distance(q_reach, obstacles)
        if not removed:
            gaps.append(abs(d_arm - cfg.margin))
            removed = 0 if d_arm > cfg.margin else 3
        if removed and self.short_circuit:
            return (nan, nan, nan, nan, removed, q_reach, reach_err, d_foot, d_arm, min(gaps))

        # 4. visibility: aim the head (damped Gauss-Newton on e = z_cam x u), project, line of sight
        q = q_reach.copy()
        ha = rb.head_active
        for _ in range(cfg.head_iterations):
            p, R, J = pr.fk_jacobian(q, rb.camera_fid)
            if self.jacobian_noise:
                J = J + self.jacobian_noise * self._rng.standard_normal(J.shape)
            u = p_target - p
            u = u / (np.linalg.norm(u) + 1e-9)
            err = _cross(R[:, 2], u)
            if R[:, 2] @ u < 0.0:
                err = err + R[:, 0]
            Ja = J[3:, ha]
            q[ha] += Ja.T @ np.linalg.solve(Ja @ Ja.T + 1e-4 * _I3, err)
            q = np.clip(q, rb.lower, rb.upper)
        q_view = q
        p_cam, R_cam = pr.fk(q_view, rb.camera_fid)
        p_cam_target = R_cam.T @ (p_target - p_cam)
        fx, fy, cx, cy, width, height = camera
        z = p_cam_target[2]
        u_px = fx * p_cam_target[0] / max(z, 1e-6) + cx
        v_px = fy * p_cam_target[1] / max(z, 1e-6) + cy
        m = cfg.image_margin
        in_view = (cfg.min_depth < z < cfg.max_depth) and (m < u_px < width - m) and (m < v_px < height - m)
        line = p_target - p_cam
        sight_end = p_target - 0.03 * line / (np.linalg.norm(line) + 1e-9)
        clear = not segment_world_hit(p_cam, sight_end, world_sight)
        if not removed:
            gaps += [abs(z - cfg.min_depth), abs(z - cfg.max_depth), abs(u_px - m), abs(u_px - (width - m)),
                     abs(v_px - m), abs(v_px - (height - m))]  # fmt: skip
            if self.diagnostics and segment_world_hit(p_cam, sight_end, world_sight, self.eps) != segment_world_hit(
                p_cam, sight_end, world_sight, -self.eps
            ):
                gaps.append(0.0)
            removed = 0 if (in_view and clear) else 4

        # 5. drive: the cell of the free-space map
        if not removed:
            drivable, origin, res = self._free
            i, j = (int(v) for v in np.floor((pose[:2] - origin) / res))
            n = drivable.shape[0]
            inside = 0 <= i < n and 0 <= j < n
            if inside:
                c = origin + (np.array([i, j]) + 0.5) * res  # distance to the cell's border
                gaps.append(float(np.min(res / 2 - np.abs(pose[:2] - c))))
            removed = 0 if (inside and drivable[i, j]) else 5

        # scores
        p_wrist = pr.fk(q_reach, rb.wrist_fid)[0]
        s_d = scores.distance_score(p_base, p_target, cfg.delta_star, cfg.sigma_d)
        s_oee = scores.ee_opposition_score(p_target, p_anchor_ee, p_wrist)
        s_obase = scores.base_opposition_score(p_target, p_base, T_anchor)
        s = weights[0] * s_d + weights[1] * s_oee + weights[2] * s_obase
        return (float(s), s_d, s_oee, s_obase, removed, q_view.copy(), reach_err, d_foot, d_arm, min(gaps))
