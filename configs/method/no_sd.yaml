# Ablation: JOIN without the distance term S_d (w_d = 0).
name: no_sd
base: join
grasp: join
weights: [0.0, 0.35, 0.35]
