"""Running a one-candidate kernel on the candidates an earlier filter kept, and only on those.

Both phases filter in order and attribute each removed candidate to the first filter that removes
it, so a later, costly filter (Phase 2's arm clearance, head aiming and line of sight; Phase 3's
IK, ranking, base check and rollout, and its arm clearance) changes no verdict where an earlier one
already removed the candidate. On the default grids only a small part of the candidates survive
the cheap early filters (Phase 2's footprint and reach: ~3 % of 5292; Phase 3's gripper: ~10-35 %
of 256, and its gripper, IK and base: ~2-4 %), so `map_where`
evaluates the costly kernel on the survivors only, a fixed number at a time (static shapes, one
compiled step), in a `lax.while_loop` whose trip count is ceil(survivors / chunk).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def map_where(fn, mask, xs, fill, chunk: int):
    """``fn`` (one row of ``xs``, a pytree -> a pytree) on the rows where ``mask`` holds, ``fill`` elsewhere.

    ``xs``: a pytree of arrays with one leading axis n; ``mask``: [n] bool; ``fill``: a pytree of
    [n, ...] arrays shaped like ``jax.vmap(fn)(xs)``, the value of every row ``fn`` does not run
    on. The rows where ``mask`` holds are taken in index order, ``chunk`` per step of a
    `lax.while_loop` (one vmapped, compiled step; the last one partial), and their results
    scattered into ``fill``: every such row holds exactly ``fn(row)``, as ``jax.vmap(fn)(xs)``
    would give it, and the work is proportional to the number of rows kept.
    """
    n = mask.shape[0]
    chunk = max(1, min(int(chunk), n))
    n_steps = -(-n // chunk)
    # the kept rows first, in index order, then the rest; padded to whole steps with n (dropped)
    order = jnp.argsort(~mask, stable=True).astype(jnp.int32)
    order = jnp.concatenate([order, jnp.full((n_steps * chunk - n,), n, jnp.int32)])
    count = jnp.sum(mask, dtype=jnp.int32)

    def step(carry):
        i, out = carry
        idx = jax.lax.dynamic_slice(order, (i * chunk,), (chunk,))
        idx = jnp.where(i * chunk + jnp.arange(chunk) < count, idx, n)  # only kept rows are written
        rows = jax.tree.map(lambda x: x[jnp.minimum(idx, n - 1)], xs)
        part = jax.vmap(fn)(rows)
        return i + 1, jax.tree.map(lambda full, p: full.at[idx].set(p, mode="drop"), out, part)

    _, out = jax.lax.while_loop(lambda c: c[0] * chunk < count, step, (jnp.zeros((), jnp.int32), fill))
    return out
