# JOIN as specified: Phase 2 argmax S (paper eq. 1), Phase 3 argmax w_task = w_cmb * sigma.
defaults:  # every MethodConfig field at its default (stored from the dataclass), then this file's
  - /joinjax/method@_here_: defaults
  - _self_
name: join
base: join
grasp: join
weights: [0.30, 0.35, 0.35]
