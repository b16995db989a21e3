# The paper's task-agnostic baseline in spirit (a STAND-IN for AnyGrasp + SAM3, neither runs
# here): the feasible base pose nearest the target, then a geometric grasp sampler on the
# target object's segmented close-range cloud ranked by grasp quality
# (joinjax.evaluation.baseline). weights only feed the shared Phase-2 grid evaluation.
name: anygrasp_standin
base: proximity
grasp: geometric
weights: [1.0, 0.0, 0.0]
sampler:
  n_samples: 160       # surface points grasps are sampled at
  n_rolls: 4           # finger axes per point (half turn)
  depths: [0.0, 0.015] # m the grasp centre is pushed in along the approach
  k_normals: 12        # neighbours of the PCA normal
  min_points: 15       # object points needed between the fingers
  open_width: 0.10     # m
  ik_top_k: 48         # best-quality candidates checked for reachability
  seed: 0
