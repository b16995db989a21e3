# @package _global_
# The paper's Table 2 in simulation, with the teleop ceiling, the baselines and every ablation,
# on every scene of configs/scene/ (glob: a new scene file joins the table without an edit here).
#   joinjax eval -m experiment=paper_table
#   python experiments/report.py experiments/results/paper_table --out experiments/results/paper_table
# One Hydra job per (method, scene) runs seeds 0 .. n_seeds - 1 of it, n_seeds looked up per
# method below (Hydra's basic sweeper multiplies its params, so the seed count rides on the
# method instead of being a swept axis): 30 for join / join_plus / the stand-in, 10 for the
# teleop oracle (each of its trials executes up to 8 x 16 grasps), 20 for the others.
sweep: paper_table
seeds_per_method:
  join: 30
  join_plus: 30
  anygrasp_standin: 30
  teleop_oracle: 10
  random_grasp: 20
  no_sd: 20
  no_soee: 20
  no_sobase: 20
  isotropic: 20
  no_runway: 20
seed: 0
n_seeds: ${seeds_per_method.${method.name}}
hydra:
  sweeper:
    params:
      method: join,join_plus,anygrasp_standin,teleop_oracle,random_grasp,no_sd,no_soee,no_sobase,isotropic,no_runway
      scene: glob(*)
