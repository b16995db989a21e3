# JOIN as specified: Phase 2 argmax S (paper eq. 1), Phase 3 argmax w_task = w_cmb * sigma.
name: join
base: join
grasp: join
weights: [0.30, 0.35, 0.35]
