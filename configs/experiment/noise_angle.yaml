# @package _global_
# VLM direction error: every direction turned by exactly 0..30 degrees.
#   joinjax eval -m experiment=noise_angle
sweep: noise
n_seeds: 10
hydra:
  sweeper:
    params:
      noise.angle_deg: 0,5,10,15,20,25,30
      method: join,isotropic
      scene: box_lift,stir_pot,pour,open_bottle
