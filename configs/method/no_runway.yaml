# Ablation: rank grasps by w_cmb alone (no runway penalty sigma).
name: no_runway
base: join
grasp: no_runway
weights: [0.30, 0.35, 0.35]
