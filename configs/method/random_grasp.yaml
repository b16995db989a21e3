# Ablation: JOIN's base pose, a grasp drawn uniformly from Phase 3's feasible candidates.
name: random_grasp
base: join
grasp: random
weights: [0.30, 0.35, 0.35]
