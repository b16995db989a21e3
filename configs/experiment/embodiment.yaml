# @package _global_
# The embodiment table: JOIN with every registered anchor x complement pair (joinjax.robots),
# on every scene of configs/scene/ (glob: a new scene file joins the table without an edit here),
# seeds 0-19 of each; the robots are part of every trial's key and every row (anchor, complement).
#   joinjax eval -m experiment=embodiment
#   python experiments/report.py experiments/results/embodiment --out experiments/results/embodiment
# One Hydra job per (anchor, complement, scene) runs its 20 seeds with one compiled planner
# (2 x 2 pairs x 8 scenes = 32 jobs, 640 trials).
sweep: embodiment
seed: 0
n_seeds: 20
hydra:
  sweeper:
    params:
      method: join
      robots.anchor: kinova_gen3,jaco2
      robots.complement: stretch3,tiago
      scene: glob(*)
