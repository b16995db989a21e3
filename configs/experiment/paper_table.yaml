# @package _global_
# The paper's Table 2 in simulation: JOIN vs the task-agnostic baseline on its four tasks.
#   joinjax eval -m experiment=paper_table
sweep: paper_table
n_seeds: 10
hydra:
  sweeper:
    params:
      method: join,anygrasp_standin
      scene: box_lift,open_bottle,stir_pot,pour
      seed: 0,10
