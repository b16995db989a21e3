"""The rerun blueprint of a plan's recording: the 3-D scene, the head camera, a top-down view of
the Phase-2 grid and a close view of the Phase-3 candidates, with eye controls."""

from __future__ import annotations

import numpy as np

#: the views of `blueprint`: name -> what it shows (entity path queries)
BLUEPRINT_VIEWS = {
    "scene": ["+ world/**"],
    "head camera": ["+ world/camera/head/**"],
    "Phase 2: base-pose grid": ["+ world/scene/**", "+ world/anchor/**", "+ world/phase1/**", "+ world/phase2/**"],
    "Phase 3: grasp candidates": ["+ world/scene/objects/**", "+ world/scene/table/**", "+ world/camera/cloud",
                                  "+ world/phase3/**", "+ world/complement/**"],
    "plan": ["+ plan/summary"],
    "step": ["+ plan/phase"],
}  # fmt: skip

#: eyes of the phase views: Phase 2 from this far above p* (m), Phase 3 from this far from p*_refined
_GRID_EYE_HEIGHT = 3.0
_GRASP_EYE_DISTANCE = 0.6


def blueprint(plan):
    """The rerun blueprint of a plan's recording (see the module docstring): the 3-D scene, the
    head camera, the Phase-2 grid seen from ``_GRID_EYE_HEIGHT`` above p* (x right, y up) and
    the Phase-3 candidates from ``_GRASP_EYE_DISTANCE`` off p*_refined, on the side of the
    selected approach (the eye sits at p*_refined - d * approach, raised 0.3 d)."""
    import rerun.blueprint as rrb

    (grid_eye, grid_target), (grasp_eye, grasp_target) = _phase_eyes(plan)
    v = BLUEPRINT_VIEWS
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(
                rrb.Spatial3DView(origin="world", contents=v["scene"], name="scene"),
                rrb.Tabs(
                    rrb.Spatial2DView(origin="world/camera/head", contents=v["head camera"], name="head camera"),
                    rrb.Spatial3DView(
                        origin="world", contents=v["Phase 2: base-pose grid"], name="Phase 2: base-pose grid",
                        eye_controls=rrb.archetypes.EyeControls3D(
                            kind=rrb.components.Eye3DKind.Orbital, position=grid_eye, look_target=grid_target,
                            eye_up=[0.0, 0.0, 1.0]),
                    ),
                    rrb.Spatial3DView(
                        origin="world", contents=v["Phase 3: grasp candidates"], name="Phase 3: grasp candidates",
                        eye_controls=rrb.archetypes.EyeControls3D(
                            kind=rrb.components.Eye3DKind.Orbital, position=grasp_eye, look_target=grasp_target,
                            eye_up=[0.0, 0.0, 1.0]),
                    ),
                    active_tab="head camera",
                ),
                column_shares=[3, 2],
            ),
            rrb.Horizontal(
                rrb.TextDocumentView(origin="plan/summary", contents=v["plan"], name="plan"),
                rrb.TextDocumentView(origin="plan/phase", contents=v["step"], name="step"),
            ),
            row_shares=[4, 1],
        ),
        collapse_panels=False,
    )  # fmt: skip


def _phase_eyes(plan):
    """((eye, target) of the Phase-2 view, (eye, target) of the Phase-3 view), world frame:
    Phase 2 looks down at the floor under p* from ``_GRID_EYE_HEIGHT`` above p* (1 mm south, so
    the up vector z stays defined); Phase 3 looks at p*_refined from
    p*_refined - d a + (0, 0, 0.3 d), d = ``_GRASP_EYE_DISTANCE``, a the selected approach."""
    p = np.asarray(plan.p_world_target, np.float64)
    q = np.asarray(plan.p_world_target if plan.p_world_target_refined is None else plan.p_world_target_refined,
                   np.float64)  # fmt: skip
    a = np.asarray(plan.approach_world, np.float64)
    a = a / max(float(np.linalg.norm(a)), 1e-9)
    grid = (p + np.array([0.0, -1e-3, _GRID_EYE_HEIGHT]), np.array([p[0], p[1], 0.0]))
    grasp = (q - _GRASP_EYE_DISTANCE * a + np.array([0.0, 0.0, 0.3 * _GRASP_EYE_DISTANCE]), q)
    return grid, grasp
