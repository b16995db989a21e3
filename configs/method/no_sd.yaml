# Ablation: JOIN without the distance term S_d (w_d = 0).
defaults:  # every MethodConfig field at its default (stored from the dataclass), then this file's
  - /joinjax/method@_here_: defaults
  - _self_
name: no_sd
base: join
grasp: join
weights: [0.0, 0.35, 0.35]
