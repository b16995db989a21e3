# The paper's task-agnostic baseline in spirit (a STAND-IN for AnyGrasp + SAM3, neither runs
# here; joinjax/evaluation/baseline.py says what it is and is not). Base pose as OK-Robot picks
# it: among the Phase-2 grid's FEASIBLE poses, the nearest one at the arm's comfortable reach,
# facing the target (base_rule). Grasps: a geometric sampler on the target object's segmented
# close-range cloud, ranked by antipodal quality, its approach swept collision-free. None of
# JOIN's scores are used; weights only feed the shared Phase-2 grid evaluation.
name: anygrasp_standin
base: comfortable
grasp: geometric
weights: [1.0, 0.0, 0.0]
max_bases: 8           # base poses ranked by its own rule (the next ones after a failed drive)
adjust_bases: 3
base_rule:
  reach_extension: 0.26  # m of arm extension: the comfortable reach (half of 0.52 m)
  facing_weight: 0.2     # m/rad: the target off the arm's line
  drive_weight: 0.05     # m/m: the nearest such pose from the start
  min_separation: 0.15   # m / deg between successive ranked poses
  min_separation_deg: 30.0
sampler:
  n_samples: 160       # surface points grasps are sampled at
  n_rolls: 4           # finger axes per point (half turn)
  depths: [0.0, 0.015] # m the grasp centre is pushed in along the approach
  k_normals: 12        # neighbours of the PCA normal
  min_points: 15       # object points needed between the fingers
  open_width: 0.10     # m
  ik_top_k: 48         # best-quality candidates checked for reachability
  approach_distance: 0.10  # m swept back along the approach (its own fingers vs the cloud)
  approach_step: 0.02  # m between swept poses
  approach_top_k: 64   # best-quality candidates whose approach is swept
  pregrasp_standoff: 0.05  # m of pre-grasp room along the approach the IK solution must leave
  seed: 0
