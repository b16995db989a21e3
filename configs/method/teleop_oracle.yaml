# The teleop upper bound (the paper's "Teleop"): not a ranking but a search by EXECUTION. At each
# of the max_bases best feasible Phase-2 poses (by S, each 0.15 m / 30 deg from the ones before)
# it executes the max_grasps best Phase-3 candidates (by w_task) and keeps the first that
# succeeds: the ceiling of the table. Rows record oracle_executions / oracle_bases_tried.
defaults:  # every MethodConfig field at its default (stored from the dataclass), then this file's
  - /joinjax/method@_here_: defaults
  - _self_
name: teleop_oracle
base: oracle
grasp: oracle
weights: [0.30, 0.35, 0.35]
max_bases: 8
max_grasps: 16
adjust_bases: 0
