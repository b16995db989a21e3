# @package _global_
# A small, fast sweep (coarse planner): 2 scenes x 2 seeds, for CI and a first look.
#   joinjax eval -m experiment=smoke
sweep: smoke
adjustment: true
planner:
  base_pose: {spacing: 0.2, n_headings: 6}
  grasp: {n_seeds: 2, point_bucket: 2048}
hydra:
  sweeper:
    params:
      scene: box_lift,pour
      seed: 0,1
