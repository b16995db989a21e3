# @package _global_
# Phase-2 weights over the whole simplex at step 0.05 (231 points); weights are traced, so the
# sweep never recompiles. The grasp adjustment is left out (success is the plotted quantity).
#   joinjax eval -m experiment=weight_simplex
sweep: weight_simplex
n_seeds: 3
adjustment: false
hydra:
  sweeper:
    params:
      simplex_index: range(0,231)
      scene: box_lift,stir_pot,pour,open_bottle
