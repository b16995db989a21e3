"""Phase 3 (grasp) in numpy + Pinocchio, one candidate at a time: the test oracle and the
benchmark peer of `joinjax.grasp`.

The same candidates, filters, seeds, IK and ranking as `joinjax.grasp` (`gripper_collision`,
`grasp_stage`), in the complement's base frame B. Per candidate k = i M + j (approach a_i of a Fibonacci sphere,
roll phi_j = j roll_range / M, R = [x, y0, z0] Rx(phi) with x = a, z0 = up projected off a):

1. gripper collision: points of the cloud inside the palm box, or inside a finger box but not
   between the fingers (boxes grown by ``collision_margin``), counted; more than
   ``max_colliding_points`` removes the candidate (`joinjax.reference.gripper`: the MJCF's
   boxes opened about the URDF's finger joints, not the planner's `GripperModel`);
2. IK: ``n_seeds`` seeds (the analytic wrist solution, then wrist-yaw offsets 0, +pi/4, -pi/4,
   ...), each ``ik_iterations`` steps of 6-D damped least squares on link_grasp_center over the
   virtual base joints and the arm (e = [p* - p; w_rot log(R* R^T)], lambda = ik_damping
   ||e||^2 + 1e-9, clipped to the base-frame bounds); the seed with the smallest
   pos_err + w_rot rot_err (converged first) is kept; converged at pos_tol / rot_tol;
3. base collision: the footprint boxes of the MJCF at q*, composed with the Phase-2 pose,
   against ``problem.obstacles`` (exact distances, MuJoCo + coal: `joinjax.reference.collision`);
4. arm collision (``arm_collision``): every MJCF collision geom that moves with the lift but the
   gripper's palm and fingers, at q* and at q* with the lift raised by each of
   ``arm_check_lifts`` (clipped at its upper limit), and at the pre-grasp (q* moved
   ``arm_check_standoff`` back along the approach by one weighted resolved-rate step,
   `ReferenceGrasp.pregrasp_q`), against ``problem.world`` (everything known), exact distances
   as in 3, clearance > ``arm_margin``;
the task-motion rollout (filter 5 of `joinjax.grasp`) is not mirrored (off in the tests);

ranked at q* by w_task = (beta_v ||J_p^T d_v|| + beta_w ||J_r^T d_w||) tanh(Delta_limit / t)
(paper eqs. (5)-(8)), J the LOCAL_WORLD_ALIGNED Jacobian over the IK's columns, the virtual
joints' runway limits their free travel (``base_runway``: the footprint clearance sampled along
each within ``virtual_limits``); best = the
feasible candidate of largest w_task, ties within ``TIE_TOL`` to the wrist roll nearest
mid-range. Kinematics: Pinocchio on the same MJCF. The runway is the reference's own (exact
footprint, so never shorter than the planner's); ``runway=`` ranks with a given one instead.
``threshold_gap``: the smallest distance of any valid point to a face of the (grown) gripper
boxes or the grasp region, and of the chosen seed's errors to the IK tolerances, so a test can
tell a genuine verdict disagreement from a knife edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from joinjax.grasp import TIE_TOL, GraspConfig
from joinjax.reference import scores
from joinjax.reference.base_pose import _cross
from joinjax.reference.collision import CoalWorld, MjRobot, NumpyWorld
from joinjax.reference.gripper import ReferenceGripper
from joinjax.reference.kinematics import PinocchioStretch, load_stretch
from joinjax.robots import assets_dir, stretch3
from joinjax.robots.stretch3 import ARM_JOINTS, BASE_JOINTS
from joinjax.robots.stretch3 import TOOL_FRAME as GRASP_FRAME

#: codes of ``removed_by``: the planner's `joinjax.grasp.FILTERS`, written out (compared code by
#: code; the agreement test checks the names match)
FILTERS = ("feasible", "gripper_collision", "ik", "base_collision", "arm_collision", "rollout")

GOLDEN_ANGLE = np.pi * (3.0 - np.sqrt(5.0))
PARALLEL_TOL = 1.0 - 1e-6


# ----------------------------------------------------------------------------- geometry
def fibonacci_sphere(n: int) -> np.ndarray:
    """z_k = 1 - (2k + 1)/n, r_k = sqrt(1 - z_k^2), psi_k = k * golden angle."""
    k = np.arange(n, dtype=np.float64)
    z = 1.0 - (2.0 * k + 1.0) / n
    r = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    return np.stack([r * np.cos(k * GOLDEN_ANGLE), r * np.sin(k * GOLDEN_ANGLE), z], axis=-1)


def rotation_from_approach_roll(a, phi) -> np.ndarray:
    """R = [x, y0, z0] Rx(phi): x = a, z0 = +z projected off x (+x if parallel), y0 = z0 x x."""
    x = a / np.linalg.norm(a)
    ref = np.array([1.0, 0.0, 0.0]) if abs(x[2]) > PARALLEL_TOL else np.array([0.0, 0.0, 1.0])
    z0 = ref - (ref @ x) * x
    z0 = z0 / np.linalg.norm(z0)
    y0 = _cross(z0, x)
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([x, c * y0 + s * z0, -s * y0 + c * z0], axis=-1)


def so3_log(R) -> np.ndarray:
    """Rotation vector of R (axis * angle): scipy's ``Rotation.from_matrix(R).as_rotvec()``
    (independent of the planner's jaxlie)."""
    return Rotation.from_matrix(np.asarray(R, np.float64)).as_rotvec()


def _unit_or_zero(d) -> np.ndarray:
    n = np.linalg.norm(d)
    return d / n if n > 1e-9 else np.zeros(3)


# ----------------------------------------------------------------------------- static model
class ReferenceGraspModel:
    """Pinocchio model, gripper (`ReferenceGripper`), footprint geoms (MuJoCo + coal), IK columns
    and bounds of Phase 3 under ``cfg``."""

    def __init__(self, cfg: GraspConfig, mjcf_path=None, urdf_path=None):
        cfg = cfg.for_robot(stretch3.SPEC)  # the Stretch's virtual joints unless the config names them
        path = str(mjcf_path or assets_dir() / "robots" / "stretch3.xml")
        self.pin: PinocchioStretch = load_stretch(path) if mjcf_path is None else PinocchioStretch(path)
        self.gripper = ReferenceGripper.build(path, cfg.open_width, urdf_path)
        self.mj = MjRobot(path, stretch3.JOINTS)
        self.footprint = self.mj.geoms(self.mj.footprint_geoms)
        self.arm_geoms = self.mj.geoms(self.mj.grasp_arm_geoms)
        idx = {name: stretch3.JOINTS.index(name) for name in BASE_JOINTS + ARM_JOINTS}
        virtual = [idx[j] for j in cfg.virtual_joints]
        self.active = np.array(virtual + [idx[j] for j in ARM_JOINTS], int)
        lower, upper = self.pin.lower.copy(), self.pin.upper.copy()
        for name in BASE_JOINTS:
            lower[idx[name]] = upper[idx[name]] = 0.0
        for name, (lo, hi) in zip(cfg.virtual_joints, cfg.virtual_limits):
            lower[idx[name]], upper[idx[name]] = lo, hi
        self.lower, self.upper = lower, upper
        self.runway_lower, self.runway_upper = self.pin.lower[self.active].copy(), self.pin.upper[self.active].copy()
        self.runway_lower[: len(virtual)], self.runway_upper[: len(virtual)] = -np.inf, np.inf
        self.base_idx = [idx[j] for j in BASE_JOINTS]
        self.lift, self.arm = idx["joint_lift"], idx["joint_arm"]
        self.yaw, self.pitch, self.roll = idx["joint_wrist_yaw"], idx["joint_wrist_pitch"], idx["joint_wrist_roll"]
        self.fid = self.pin.frame_id(GRASP_FRAME)
        k = np.arange(1, cfg.n_seeds)
        self.yaw_offsets = np.concatenate([[0.0], np.where(k % 2 == 1, 1.0, -1.0) * ((k + 1) // 2) * (np.pi / 4)])

    def collision(self, cfg: GraspConfig, R, p, points, valid, diagnostics: bool = True) -> tuple[int, float]:
        """(colliding points, smallest gap of a valid point to a decision boundary; inf without
        ``diagnostics``): `ReferenceGripper.collisions` grown by ``cfg.collision_margin``."""
        return self.gripper.collisions(R, p, points, valid, cfg.collision_margin, diagnostics)


# ----------------------------------------------------------------------------- result
@dataclass(frozen=True)
class ReferenceGraspResult:
    """Per-candidate arrays (the fields of `joinjax.grasp.GraspResult`, plus ``threshold_gap``)."""

    R_base_grasp: np.ndarray  # [K, 3, 3]
    approach: np.ndarray
    roll: np.ndarray
    n_colliding: np.ndarray
    collision: np.ndarray
    ik_converged: np.ndarray
    pos_err: np.ndarray
    rot_err: np.ndarray
    q_star: np.ndarray  # world configuration
    q_star_base: np.ndarray
    w_dir_v: np.ndarray
    w_dir_w: np.ndarray
    w_cmb: np.ndarray
    sigma: np.ndarray
    w_task: np.ndarray
    score: np.ndarray
    removed_by: np.ndarray
    threshold_gap: np.ndarray
    base_clearance: np.ndarray  # [K] m, exact footprint clearance at q* (every candidate)
    arm_clearance: np.ndarray  # [K] m, exact arm clearance at q* and raised (+inf when the filter is off)
    runway: tuple  # (lower, upper) of the virtual joints' travel the ranking used
    runway_clearance: np.ndarray  # [n_virtual] m, least exact footprint clearance over the runway's samples
    best: int
    feasible_count: int

    def counts(self) -> dict[str, int]:
        return {name: int(np.sum(self.removed_by == i)) for i, name in enumerate(FILTERS)}


# ----------------------------------------------------------------------------- the loop
class ReferenceGrasp:
    """``ReferenceGrasp(cfg)(problem)``: Phase 3 over every candidate (or ``indices``), in a loop.

    ``problem`` is a `joinjax.grasp.GraspProblem` (read as float64). ``jacobian_noise`` adds
    Gaussian noise to every IK Jacobian (the conditioning probe of the tests); without
    ``diagnostics`` the collision test skips ``threshold_gap`` (benchmarking).
    """

    #: the constant of the IK's damping (``joinjax.robots.ik.IKConfig.damping_floor``: 1e-9)
    dls_floor = 1e-9

    def __init__(self, cfg: GraspConfig = GraspConfig(), model: ReferenceGraspModel | None = None,
                 jacobian_noise: float = 0.0, seed: int = 0, diagnostics: bool = True):  # fmt: skip
        self.cfg = cfg = cfg.for_robot(stretch3.SPEC)
        self.model = model or ReferenceGraspModel(cfg)
        self.jacobian_noise = jacobian_noise
        self.diagnostics = diagnostics
        self._rng = np.random.default_rng(seed)

    def candidates(self):
        """(R[K, 3, 3], a[K, 3], phi[K]), k = i * M + j."""
        cfg = self.cfg
        a = np.repeat(fibonacci_sphere(cfg.n_directions), cfg.n_rolls, axis=0)
        phi = np.tile(np.arange(cfg.n_rolls, dtype=np.float64) * (cfg.roll_range / cfg.n_rolls), cfg.n_directions)
        return np.array([rotation_from_approach_roll(a_k, phi_k) for a_k, phi_k in zip(a, phi)]), a, phi

    def __call__(self, problem, indices=None, runway=None) -> ReferenceGraspResult:
        """``runway``: (lower, upper) of the virtual joints' travel to rank with instead of the
        reference's own (the agreement test ranks with the planner's runway once it has checked
        it against this one; the exact footprint gives a longer runway than the spheres)."""
        cfg, model = self.cfg, self.model
        f = lambda x: np.asarray(x, np.float64)  # noqa: E731
        p_target = f(problem.p_base_target)
        d_v, d_w = _unit_or_zero(f(problem.d_base_linear)), _unit_or_zero(f(problem.d_base_angular))
        betas, base_pose = f(problem.betas), f(problem.base_pose)
        points, valid = f(problem.points), np.asarray(problem.valid, bool)
        q_base = f(problem.q_nominal).copy()
        q_base[model.base_idx] = 0.0
        self._obstacles, self._base_pose = CoalWorld(NumpyWorld.from_world(problem.obstacles)), base_pose
        self._world = CoalWorld(NumpyWorld.from_world(problem.world)) if cfg.arm_collision else None
        self._runway = (model.runway_lower.copy(), model.runway_upper.copy())
        nv = len(cfg.virtual_joints)
        self._runway_clearance = np.full(nv, np.inf)
        if runway is not None:
            self._runway[0][:nv], self._runway[1][:nv] = (f(r).reshape(nv) for r in runway)
        elif cfg.base_runway:  # the virtual joints' free travel (grasp.base_travel_limits)
            for j, (lo, hi) in enumerate(cfg.virtual_limits):
                n = max(2, int(np.ceil((hi - lo) / cfg.base_runway_step)) + 1)
                v = np.linspace(lo, hi, n)
                d = []
                for x in v:
                    q = q_base.copy()
                    q[model.active[j]] = x
                    d.append(self.base_clearance(q))
                self._runway_clearance[j] = min(d)
                blocked = np.array(d) <= cfg.base_margin
                self._runway[0][j] = max([lo] + [x for x, b in zip(v, blocked) if b and x < 0])
                self._runway[1][j] = min([hi] + [x for x, b in zip(v, blocked) if b and x > 0])
        R_all, a_all, phi_all = self.candidates()
        ks = np.arange(len(a_all)) if indices is None else np.asarray(indices)
        rows = [self.evaluate(R_all[k], a_all[k], phi_all[k], p_target, d_v, d_w, betas, points, valid, q_base) for k in ks]
        n_col, gap_c, conv, pos_err, rot_err, q_b, w_v, w_w, w_cmb, sigma, w_task, removed, gap_ik, base_clear, arm_clear = (
            np.array(c) for c in zip(*rows))
        # the base joints in the world: planar composition with the Phase-2 pose
        c, s = np.cos(base_pose[2]), np.sin(base_pose[2])
        q_w = q_b.copy()
        bx, by, bt = model.base_idx
        q_w[:, bx] = base_pose[0] + c * q_b[:, bx] - s * q_b[:, by]
        q_w[:, by] = base_pose[1] + s * q_b[:, bx] + c * q_b[:, by]
        q_w[:, bt] = base_pose[2] + q_b[:, bt]
        feasible = removed == 0
        score = np.where(feasible, w_task, -np.inf)
        top = np.max(score)
        near = score >= top - TIE_TOL * max(1.0, abs(top))
        roll_mid = 0.5 * (model.upper[model.roll] + model.lower[model.roll])
        best = int(np.argmin(np.where(near, np.abs(q_b[:, model.roll] - roll_mid), np.inf)))
        return ReferenceGraspResult(
            R_base_grasp=R_all[ks], approach=a_all[ks], roll=phi_all[ks], n_colliding=n_col,
            collision=n_col > cfg.max_colliding_points, ik_converged=conv, pos_err=pos_err, rot_err=rot_err,
            q_star=q_w, q_star_base=q_b, w_dir_v=w_v, w_dir_w=w_w, w_cmb=w_cmb, sigma=sigma, w_task=w_task,
            score=score, removed_by=removed.astype(np.int32), threshold_gap=np.minimum(gap_c, gap_ik),
            base_clearance=base_clear, arm_clearance=arm_clear, runway=(self._runway[0][:nv].copy(), self._runway[1][:nv].copy()),
            runway_clearance=self._runway_clearance.copy(), best=best,
            feasible_count=int(feasible.sum()),
        )  # fmt: skip

    # ------------------------------------------------------------------ one candidate
    def _world_q(self, q_b) -> np.ndarray:
        m, (x0, y0, t0) = self.model, self._base_pose
        bx, by, bt = m.base_idx
        q_w = np.asarray(q_b, np.float64).copy()
        c, s = np.cos(t0), np.sin(t0)
        q_w[bx], q_w[by], q_w[bt] = x0 + c * q_b[bx] - s * q_b[by], y0 + s * q_b[bx] + c * q_b[by], t0 + q_b[bt]
        return q_w

    def base_clearance(self, q_b) -> float:
        """Footprint clearance (m) at the base-frame configuration ``q_b`` (world obstacles)."""
        return self.model.footprint.distance(self._world_q(q_b), self._obstacles)

    def arm_clearance(self, q_b) -> float:
        """Filter 4: the least clearance (m) of the arm's geoms to everything known, at ``q_b``
        and with the lift raised by each of ``arm_check_lifts`` (clipped at its upper limit)."""
        m, best = self.model, np.inf
        qs = []
        for dz in self.cfg.arm_check_lifts:
            q = np.asarray(q_b, np.float64).copy()
            q[m.lift] = min(q[m.lift] + dz, m.pin.upper[m.lift])
            qs.append(q)
        if self.cfg.arm_check_standoff > 0:
            qs.append(self.pregrasp_q(q_b))
        for q in qs:
            best = min(best, m.arm_geoms.distance(self._world_q(q), self._world))
        return best

    def pregrasp_q(self, q_b) -> np.ndarray:
        """q_b with the grasp frame ``arm_check_standoff`` back along its x axis (the approach),
        orientation held: one step dq = W^-1 J^T (J W^-1 J^T + lambda I)^-1 [-s x; 0] over the
        IK's columns (W the task joint costs, lambda ``rollout_damping``), clipped to the bounds."""
        cfg, m = self.cfg, self.model
        q = np.asarray(q_b, np.float64).copy()
        _, R, J = m.pin.fk_jacobian(q, m.fid)
        w_inv = 1.0 / np.asarray(cfg.joint_cost(stretch3.SPEC), np.float64)
        Ja = J[:, m.active]
        e = np.concatenate([-cfg.arm_check_standoff * R[:, 0], np.zeros(3)])
        q[m.active] += w_inv * (Ja.T @ np.linalg.solve((Ja * w_inv) @ Ja.T + cfg.rollout_damping * np.eye(6), e))
        return np.clip(q, m.lower, m.upper)

    def seeds(self, q_base, a, phi, p_target) -> list[np.ndarray]:
        """The analytic wrist solution (yaw = atan2(a_x, -a_y), pitch = asin(a_z), roll = phi)
        with lift / arm / base x completing the translation, then wrist-yaw offsets."""
        m, pr = self.model, self.model.pin
        yaw0 = np.arctan2(a[0], -a[1])
        if yaw0 < m.lower[m.yaw]:
            yaw0 += 2 * np.pi
        pitch0 = np.arcsin(np.clip(a[2], -1.0, 1.0))
        roll0 = np.arctan2(np.sin(phi), np.cos(phi))
        out = []
        for dyaw in m.yaw_offsets:
            q = q_base.copy()
            q[m.yaw], q[m.pitch], q[m.roll], q[m.lift], q[m.arm] = yaw0 + dyaw, pitch0, roll0, 0.0, 0.0
            q = np.clip(q, m.lower, m.upper)
            d = p_target - pr.fk(q, m.fid)[0]
            q[m.lift] += d[2]
            q[m.arm] += -d[1]
            q[m.base_idx[0]] += d[0]
            out.append(np.clip(q, m.lower, m.upper))
        return out

    def ik(self, q0, p_target, R_target):
        """(q, pos_err, rot_err, J) of 6-D DLS from one seed (`joinjax.robots.ik.ik_one`)."""
        cfg, m, pr = self.cfg, self.model, self.model.pin
        w = np.array([1.0, 1.0, 1.0] + [cfg.rot_weight] * 3)
        act = m.active
        eye = np.eye(6)
        q = np.clip(q0, m.lower, m.upper)
        for _ in range(cfg.ik_iterations):
            p, R, J = pr.fk_jacobian(q, m.fid)
            if self.jacobian_noise:
                J = J + self.jacobian_noise * self._rng.standard_normal(J.shape)
            e = np.concatenate([p_target - p, so3_log(R_target @ R.T)]) * w
            Ja = J[:, act] * w[:, None]
            lam = cfg.ik_damping * (e @ e) + self.dls_floor
            q[act] += Ja.T @ np.linalg.solve(Ja @ Ja.T + lam * eye, e)
            q = np.clip(q, m.lower, m.upper)
        p, R, J = pr.fk_jacobian(q, m.fid)
        e_p, e_r = p_target - p, so3_log(R_target @ R.T)
        return q, float(np.sqrt(e_p @ e_p + 1e-30)), float(np.sqrt(e_r @ e_r + 1e-30)), J

    def evaluate(self, R_target, a, phi, p_target, d_v, d_w, betas, points, valid, q_base):
        cfg, m = self.cfg, self.model
        n_col, gap_c = m.collision(cfg, R_target, p_target, points, valid, self.diagnostics)
        collision = n_col > cfg.max_colliding_points
        if abs(n_col - cfg.max_colliding_points - 0.5) > 1.0:  # the count is not at the threshold
            gap_c = np.inf

        sols = [self.ik(q0, p_target, R_target) for q0 in self.seeds(q_base, a, phi, p_target)]
        key = [pe + cfg.rot_weight * re + (0.0 if (pe <= cfg.pos_tol and re <= cfg.rot_tol) else 1e3)
               for _, pe, re, _ in sols]  # fmt: skip
        q, pos_err, rot_err, J = sols[int(np.argmin(key))]
        converged = pos_err <= cfg.pos_tol and rot_err <= cfg.rot_tol
        gap_ik = min(abs(pos_err - cfg.pos_tol), abs(rot_err - cfg.rot_tol))

        Ja = J[:, m.active]
        bv, bw = betas
        w_v = scores.directional_manipulability(Ja[:3], d_v)
        w_w = scores.directional_manipulability(Ja[3:], d_w)
        w_cmb = bv * w_v + bw * w_w
        twist = np.concatenate([bv * d_v, bw * d_w])
        sigma = scores.runway_penalty(q[m.active], Ja, twist, self._runway[0], self._runway[1], cfg.runway_t,
                                      cfg.runway_damping)  # fmt: skip
        removed = 1 if collision else (0 if converged else 2)
        base_clear = self.base_clearance(q)
        if removed == 0 and base_clear <= cfg.base_margin:
            removed = 3
        arm_clear = self.arm_clearance(q) if cfg.arm_collision else np.inf
        if removed == 0 and arm_clear <= cfg.arm_margin:
            removed = 4
        return (n_col, gap_c, converged, pos_err, rot_err, q, w_v, w_w, w_cmb, sigma, w_cmb * sigma, removed,
                gap_ik if not collision else np.inf, base_clear, arm_clear)  # fmt: skip
