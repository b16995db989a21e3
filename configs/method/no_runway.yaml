# Ablation: rank grasps by w_cmb alone (no runway penalty sigma).
defaults:  # every MethodConfig field at its default (stored from the dataclass), then this file's
  - /joinjax/method@_here_: defaults
  - _self_
name: no_runway
base: join
grasp: no_runway
weights: [0.30, 0.35, 0.35]
