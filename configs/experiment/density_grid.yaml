# @package _global_
# Phase-2 grid density: spacing x headings (each shape compiles once per process).
#   joinjax eval -m experiment=density_grid
sweep: density
n_seeds: 5
adjustment: false
hydra:
  sweeper:
    params:
      planner.base_pose.spacing: 0.05,0.1,0.2
      planner.base_pose.n_headings: 6,12,24
      scene: box_lift,stir_pot,pour,open_bottle
