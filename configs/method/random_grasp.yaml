# Ablation: JOIN's base pose, a grasp drawn uniformly from Phase 3's feasible candidates.
defaults:  # every MethodConfig field at its default (stored from the dataclass), then this file's
  - /joinjax/method@_here_: defaults
  - _self_
name: random_grasp
base: join
grasp: random
weights: [0.30, 0.35, 0.35]
