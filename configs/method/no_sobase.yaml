# Ablation: JOIN without the base opposition term S_o,base (w_obase = 0).
defaults:  # every MethodConfig field at its default (stored from the dataclass), then this file's
  - /joinjax/method@_here_: defaults
  - _self_
name: no_sobase
base: join
grasp: join
weights: [0.30, 0.35, 0.0]
