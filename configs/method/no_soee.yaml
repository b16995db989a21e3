# Ablation: JOIN without the end-effector opposition term S_o,ee (w_oee = 0).
defaults:  # every MethodConfig field at its default (stored from the dataclass), then this file's
  - /joinjax/method@_here_: defaults
  - _self_
name: no_soee
base: join
grasp: join
weights: [0.30, 0.0, 0.35]
