"""Colours of the recordings: filter classes per phase, viridis for scores, rgba in [0, 1] to 8-bit."""

from __future__ import annotations

from typing import Sequence

import numpy as np

#: class colours of the filter layers (0 = feasible in both phases)
_PHASE2_COLOURS = {
    "feasible": (40, 180, 90),
    "collision": (220, 60, 50),
    "reach": (240, 150, 40),
    "arm_collision": (150, 80, 200),
    "visibility": (120, 130, 160),
    "drive": (30, 120, 220),
}
_PHASE3_COLOURS = {"feasible": (40, 180, 90), "gripper_collision": (220, 60, 50), "ik": (240, 150, 40),
                   "base_collision": (150, 80, 200), "arm_collision": (200, 90, 160), "rollout": (30, 120, 220)}  # fmt: skip
_OTHER_COLOUR = (200, 200, 200)

#: viridis at 0, 1/8, ..., 1 (matplotlib's table, rounded)
_VIRIDIS = np.array(
    [[68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
     [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37]], dtype=np.float64,
)  # fmt: skip


def _rgba8(rgba) -> tuple[int, int, int, int]:
    return tuple(int(round(255 * float(np.clip(c, 0.0, 1.0)))) for c in rgba)


def _viridis(values) -> np.ndarray:
    """[n, 3] uint8 viridis colours of ``values`` normalised over their finite range (NaN: grey)."""
    v = np.asarray(values, np.float64)
    out = np.tile(np.array(_OTHER_COLOUR, np.uint8), (len(v), 1))
    ok = np.isfinite(v)
    if not np.any(ok):
        return out
    lo, hi = v[ok].min(), v[ok].max()
    t = np.zeros(ok.sum()) if hi - lo < 1e-12 else (v[ok] - lo) / (hi - lo)
    x = np.linspace(0.0, 1.0, len(_VIRIDIS))
    out[ok] = np.stack([np.interp(t, x, _VIRIDIS[:, c]) for c in range(3)], axis=-1).round().astype(np.uint8)
    return out


def _annotation_context(rr, names: Sequence[str], colours: dict):
    return rr.AnnotationContext([(i, name, colours.get(name, _OTHER_COLOUR)) for i, name in enumerate(names)])
