# Ablation: JOIN without the base opposition term S_o,base (w_obase = 0).
name: no_sobase
base: join
grasp: join
weights: [0.30, 0.35, 0.0]
