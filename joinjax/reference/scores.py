"""The JOIN paper's scores in plain numpy, one candidate at a time (formulas: `joinjax.scores`)."""

from __future__ import annotations

import numpy as np

_EPS = 1e-9


def cosine(a, b) -> float:
    """cos(angle(a, b)); 0 when either vector is (numerically) zero."""
    sa, sb = float(a @ a), float(b @ b)
    if sa > _EPS**2 and sb > _EPS**2:
        return float(np.clip((a @ b) / np.sqrt(sa * sb), -1.0, 1.0))
    return 0.0


def distance_score(p_world_base, p_world_target, delta_star, sigma_d) -> float:
    """S_d = exp(-(delta - delta*)^2 / sigma_d^2), delta = ||(p* - p_base)_xy||   (eq. 2)."""
    dxy = p_world_target[:2] - p_world_base[:2]
    delta = np.sqrt(dxy @ dxy + 1e-30)
    return float(np.exp(-((delta - delta_star) ** 2) / sigma_d**2))


def ee_opposition_score(p_world_target, p_world_anchor_ee, p_world_ee) -> float:
    """S_o,ee = 1/2 (1 + cos angle(p* - p_A_ee, p_ee - p*)) on XY   (eq. 3)."""
    return 0.5 * (1.0 + cosine((p_world_target - p_world_anchor_ee)[:2], (p_world_ee - p_world_target)[:2]))


def base_opposition_score(p_world_target, p_world_base, T_world_anchor) -> float:
    """S_o,base = 1/2 (1 + cos angle(v~, p* - p_base)) on XY, v~ = R diag(1,-1,1) R^T (p* - t)   (eq. 4)."""
    R, t = T_world_anchor[:3, :3], T_world_anchor[:3, 3]
    v = R @ (np.array([1.0, -1.0, 1.0]) * (R.T @ (p_world_target - t)))
    return 0.5 * (1.0 + cosine(v[:2], (p_world_target - p_world_base)[:2]))


def directional_manipulability(J_part, d) -> float:
    """w_dir = ||J^T d^||, d^ = d / ||d|| (the paper's unit direction; 0 for ||d|| <= 1e-9)   (eq. 5)."""
    norm = float(np.linalg.norm(d))
    if not norm > 1e-9:
        return 0.0
    v = J_part.T @ (np.asarray(d) / norm)
    return float(np.sqrt(v @ v))


def time_to_limit(q, qdot, lower, upper) -> float:
    """min_i of the time joint i takes to reach the limit it moves toward (inf if none)."""
    tiny = 1e-12
    t = np.full(len(q), np.inf)
    for i in range(len(q)):
        if qdot[i] > tiny and np.isfinite(upper[i]):
            t[i] = (upper[i] - q[i]) / qdot[i]
        elif qdot[i] < -tiny and np.isfinite(lower[i]):
            t[i] = (lower[i] - q[i]) / qdot[i]
    return float(np.min(np.maximum(t, 0.0)))


def runway_penalty(q, J, twist, lower, upper, t, damping) -> float:
    """sigma = tanh(Delta_limit / t), qdot = J^T (J J^T + lambda^2 I)^-1 xi   (eq. 7)."""
    JJt = J @ J.T
    qdot = J.T @ np.linalg.solve(JJt + damping**2 * np.eye(JJt.shape[0]), twist)
    return float(np.tanh(time_to_limit(q, qdot, lower, upper) / t))
