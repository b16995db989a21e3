# The paper's task-agnostic baseline in spirit (a STAND-IN for AnyGrasp + SAM3, neither runs
# here; joinjax/evaluation/baseline.py says what it is and is not). Base pose as OK-Robot picks
# it: among the Phase-2 grid's FEASIBLE poses, the nearest one at the arm's comfortable reach,
# facing the target (base_rule). Grasps: a geometric sampler on the target object's segmented
# close-range cloud, ranked by antipodal quality, its approach swept collision-free. None of
# JOIN's scores are used; weights only feed the shared Phase-2 grid evaluation.
defaults:  # every MethodConfig field at its default (stored from the dataclass), then this file's
  - /joinjax/method@_here_: defaults
  - _self_
name: anygrasp_standin
base: comfortable
grasp: geometric
weights: [1.0, 0.0, 0.0]
max_bases: 8           # base poses ranked by its own rule (the next ones after a failed drive)
adjust_bases: 3
# base_rule (joinjax.evaluation.baseline.BaseRuleConfig) and sampler (SamplerConfig): their
# defaults, from the dataclasses; override e.g. method.sampler.n_samples=320
