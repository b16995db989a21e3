# Ablation: JOIN without the end-effector opposition term S_o,ee (w_oee = 0).
name: no_soee
base: join
grasp: join
weights: [0.30, 0.0, 0.35]
