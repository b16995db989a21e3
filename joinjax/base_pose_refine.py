"""Phase 2's optional continuous refinement (``planner.base_pose.refine``, off by default).

`joinjax.base_pose.solve_base_pose` calls `refine` on its grid result when
``BasePoseConfig.refine`` is on, with ``evaluate`` its one-candidate kernel (both stages:
`base_pose._evaluate_candidate`). This module imports nothing of joinjax (the kernel and the
result come in), so Phase 2 stays one import away.
"""

from __future__ import annotations

from dataclasses import replace

import jax
import jax.numpy as jnp


def refine(evaluate, cfg, result):
    """Continuous refinement of the ``cfg.refine_top_k`` best candidates with optax (Adam).

    Gradient ascent on  S(q) - k [ relu(m - d_foot)^2 + relu(m - d_arm)^2 + relu(e_reach - tol)^2 ]
    through the differentiable kinematics and the unrolled reach IK (``evaluate(pose)``: one
    candidate's `base_pose.CandidateEval`), starting from each grid candidate (``result``: a
    `base_pose.BasePoseResult`; ``cfg``: its `BasePoseConfig`). Each refined pose is then re-checked
    by the exact filters; it replaces the grid's best only if it is feasible and scores higher, so
    refinement never returns a worse or infeasible pose. The refined pose is appended as an extra
    candidate row.
    """
    import optax

    k = cfg.refine_top_k
    order = jnp.argsort(-result.score)[:k]
    starts = result.candidates[order]
    opt = optax.adam(cfg.refine_lr)

    def objective(pose):
        ev = evaluate(pose)
        penalty = (jax.nn.relu(cfg.margin - ev.d_footprint) ** 2 + jax.nn.relu(cfg.margin - ev.d_arm) ** 2
                   + jax.nn.relu(ev.reach_err - 0.5 * cfg.reach_tol) ** 2)  # fmt: skip
        return -(ev.score - 100.0 * penalty)

    def run(pose0):
        def step(carry, _):
            pose, state = carry
            g = jax.grad(objective)(pose)
            updates, state = opt.update(g, state, pose)
            return (optax.apply_updates(pose, updates), state), None

        (pose, _), _ = jax.lax.scan(step, (pose0, opt.init(pose0)), None, length=cfg.refine_steps)
        return pose

    refined = jax.vmap(run)(starts)
    ev = jax.vmap(evaluate)(refined)
    ok = (ev.removed_by == 0) & jnp.isfinite(result.score[order])
    gain = jnp.where(ok, ev.score, -jnp.inf)
    j = jnp.argmax(gain)
    better = gain[j] > result.score[result.best]
    pose = refined[j]
    cat = lambda a, b: jnp.concatenate([a, b[None]])  # noqa: E731
    return replace(
        result,
        candidates=cat(result.candidates, pose), score=cat(result.score, jnp.where(ok[j], ev.score[j], -jnp.inf)),
        s_d=cat(result.s_d, ev.s_d[j]), s_oee=cat(result.s_oee, ev.s_oee[j]), s_obase=cat(result.s_obase, ev.s_obase[j]),
        removed_by=cat(result.removed_by, ev.removed_by[j]), q_reach=cat(result.q_reach, ev.q_view[j]),
        reach_err=cat(result.reach_err, ev.reach_err[j]), d_footprint=cat(result.d_footprint, ev.d_footprint[j]),
        d_arm=cat(result.d_arm, ev.d_arm[j]), best=jnp.where(better, result.candidates.shape[0], result.best),
        feasible_count=result.feasible_count + ok[j],
    )  # fmt: skip
