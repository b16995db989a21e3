# Ablation: Yoshikawa's isotropic manipulability sqrt(det J J^T) instead of the directional
# w_cmb (the runway sigma kept): the grasp ranking without the task directions.
defaults:  # every MethodConfig field at its default (stored from the dataclass), then this file's
  - /joinjax/method@_here_: defaults
  - _self_
name: isotropic
base: join
grasp: isotropic
weights: [0.30, 0.35, 0.35]
