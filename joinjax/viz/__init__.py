"""Rerun visualisation of a JOIN plan: the scene, both robots, the head camera and every phase.

    from joinjax.viz import log_plan
    log_plan(plan, world, path="plan.rrd")       # a recording file (open it with `rerun plan.rrd`)
    log_plan(plan, world, spawn=True)            # a live viewer
    log_plan(plan, world, path="plan.rrd", executed=[q0, q1, ...])  # + the executed motion

One timeline, the sequence ``step``:

    0   the scene, the complement at its summon pose, the wide head view and Phase 1
    1   Phase 2: the base-pose candidates and the best pose; the complement at q_view (driven
        there, head aimed at p*) and the close-range view it takes there
    2   Phase 3: the grasp candidates, the selected grasp; the complement at q*
    3.. the executed complement configurations (``executed``), one step each

Entity paths (world frame, z up, metres; "static" = logged once, valid at every step):

    world                                  ViewCoordinates RIGHT_HAND_Z_UP (static)
    world/scene/floor, .../table,          Mesh3D (static): trimesh meshes of the MuJoCo world's
      .../wheelchair, .../user,              geoms (boxes, cylinders, capsules, spheres,
      .../room/<obstacle>,                   ellipsoids; the floor plane as a thin slab), in world
      .../objects/<object>/<part>            coordinates, coloured by the geoms' rgba
    world/anchor/<link>                    Transform3D (step 0): the Gen3 link pose at q_anchor
    world/anchor/<link>/capsules           Capsules3D (static): the link's collision capsules
    world/complement/<link>                Transform3D at every step: URDF link pose by FK of the
                                             official Stretch 3 URDF (numpy, from the complement's
                                             q at that step; joint_arm is split into l3..l0 = q/4)
    world/complement/<link>/visual         Mesh3D (static): the link's URDF visual meshes (STL);
                                             a visual over _MAX_FACES faces (the D435's .dae) is
                                             drawn as the link's collision box instead
    world/complement/<body>/collision      Boxes3D wireframe (static): the planner's collision
                                             boxes (assets/robots/stretch3.xml; every MJCF body
                                             frame is the URDF frame of the same name)
    world/complement/link_grasp_center,    Transform3D only (no geometry): the tool and head
      .../camera_color_optical_frame         camera frames at each step
    world/camera/head                      Transform3D T_world_cam + Pinhole (OpenCV axes, RDF):
                                             step 0 the wide view, step 1 the close view (arm stowed)
    world/camera/head/rgb, .../depth       Image, DepthImage (metres) of that view
    world/camera/head/target               Points2D: step 0 the Phase-1 target pixel, step 2 the
                                             Phase-3 (refined) one on the close view
    world/camera/head/trajectory           LineStrips2D: the annotation's trajectory_px, if any
    world/camera/cloud                     Points3D: that view's depth as world points, RGB colours
                                             (every ``cloud_stride``-th pixel)
    world/phase1/target                    Points3D: p_world_target
    world/phase1/anchor_tool               Points3D: the anchor's tool point (S_oee's reference)
    world/phase1/direction_linear          Arrows3D (green) from p_world_target: d_world_linear
    world/phase1/direction_angular         Arrows3D (blue) from p_world_target: d_world_angular
    world/phase2/candidates/score          Arrows3D (step 1): one per FEASIBLE candidate, from
                                             (x, y, _Z_GRID) along its heading theta, length
                                             r = 0.4 x the grid spacing, coloured by S (viridis
                                             over the feasible range)
    world/phase2/candidates/filter         Points3D (step 1): EVERY candidate, at the tip of its
                                             heading arrow (x + r cos theta, y + r sin theta),
                                             class id = removed_by (AnnotationContext, static:
                                             joinjax.base_pose.FILTERS, 0 = feasible)
    world/phase2/best                      Transform3D T_world_base of the best pose +
                                             TransformAxes3D (step 1)
    world/phase2/drivable                  Points3D (static): the centres of the drivable cells of
                                             the ``drive`` filter's floor map (`joinjax.free_space`),
                                             every other cell, on the floor
    world/phase3/target                    Points3D (step 2): p_world_target_refined
    world/phase3/candidates/w_task         Arrows3D (step 2): every candidate's approach, ending at
                                             its grasp point (length _APPROACH_LENGTH), coloured
                                             by w_task (viridis over the finite values; grey where
                                             filter 1 removed it and w_task is NaN)
    world/phase3/candidates/filter         Points3D (step 2): every candidate at its arrow's tail,
                                             pushed back by 10 % of the length per roll index,
                                             class id = removed_by (joinjax.grasp.FILTERS)
    world/phase3/grasp                     Transform3D T_world_grasp + TransformAxes3D (step 2)
    plan/summary                           TextDocument (static, markdown): `Plan.summary`
    plan/phase                             TextDocument at every step: what the step shows

The recording carries a blueprint (`blueprint`): the 3-D scene on the left; on the right the
head camera, a top-down view of the Phase-2 grid around p*, and a close view of the Phase-3
candidates around the refined target, in tabs; the plan's summary and the step's text below.
The Kinova is drawn from its MJCF collision geometry (capsules and primitive shapes): no Gen3
mesh ships with any package installable offline (pykinovagen3 has none), so none is drawn.

`log_plan` renders the two head views again from the world (``world.render`` at the summon
pose and at ``plan.q_view`` with the arm stowed: what `joinjax.planner.plan_scene` observed).

Rooms: `joinjax.viz.recording` (`log_plan` and the logger), `joinjax.viz.blueprint` (the viewer
layout), `joinjax.viz.colours` (class colours, viridis), `joinjax.viz.meshes` (MuJoCo geoms as
trimesh / rerun meshes), `joinjax.viz.urdf` (the official Stretch URDF: its visual meshes and a
numpy FK of its links).
"""

from joinjax.viz.blueprint import _GRASP_EYE_DISTANCE, _GRID_EYE_HEIGHT, BLUEPRINT_VIEWS, _phase_eyes, blueprint
from joinjax.viz.recording import ENTITY_PATHS, STEP_EXECUTED, STEP_PHASE1, STEP_PHASE2, STEP_PHASE3, TIMELINE, VizError, _Logger, log_plan
from joinjax.viz.urdf import _stretch_urdf

__all__ = ["ENTITY_PATHS", "VizError", "blueprint", "log_plan", "BLUEPRINT_VIEWS", "TIMELINE",
           "STEP_PHASE1", "STEP_PHASE2", "STEP_PHASE3", "STEP_EXECUTED", "_Logger", "_stretch_urdf",
           "_phase_eyes", "_GRID_EYE_HEIGHT", "_GRASP_EYE_DISTANCE"]  # fmt: skip
