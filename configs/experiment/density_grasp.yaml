# @package _global_
# Phase-3 candidate density: N approach directions x M rolls.
#   joinjax eval -m experiment=density_grasp
sweep: density
n_seeds: 5
adjustment: false
hydra:
  sweeper:
    params:
      planner.grasp.n_directions: 16,32,64,128
      planner.grasp.n_rolls: 2,4,8
      scene: box_lift,stir_pot,pour,open_bottle
