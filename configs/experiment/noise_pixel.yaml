# @package _global_
# VLM target-pixel error (Gaussian std, pixels).
#   joinjax eval -m experiment=noise_pixel
sweep: noise
n_seeds: 10
hydra:
  sweeper:
    params:
      noise.pixel_std: 0,2,5,10,20
      method: join,anygrasp_standin
      scene: box_lift,stir_pot,pour,open_bottle
