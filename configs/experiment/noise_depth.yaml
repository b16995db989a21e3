# @package _global_
# Depth noise (std at 1 m) and holes (fraction of the image without depth).
#   joinjax eval -m experiment=noise_depth
sweep: noise
n_seeds: 10
hydra:
  sweeper:
    params:
      noise.depth_std: 0,0.002,0.005,0.01
      noise.hole_fraction: 0,0.1,0.3
      method: join,anygrasp_standin
      scene: box_lift,stir_pot,pour,open_bottle
