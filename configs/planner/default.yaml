# The JOIN planner (joinjax.planner.PlannerConfig). Every key is optional; unknown keys are errors.
n_boxes: 96            # obstacle bucket: worlds are padded to this many boxes ...
n_capsules: 32         # ... and capsules, so scenes share one compiled planner (line of sight)
n_body_boxes: 32       # the same for the obstacles the robot body is checked against
n_body_capsules: 24
depth_window: 7        # pixels: median window of the target-pixel deprojection
tool_offset: 0.12      # m: anchor gripper TCP beyond the Gen3 pinch_site (Robotiq 2F-85)
base_pose:             # Phase 2 (joinjax.base_pose.BasePoseConfig)
  extent: 1.0          # m: half-width of the grid around the target
  spacing: 0.1         # m
  n_headings: 12
  weights: [0.30, 0.35, 0.35]   # (w_d, w_oee, w_obase), traced: changing them never recompiles
  delta_star: 0.6      # m
  sigma_d: 0.2         # m
  reach_tol: 0.01      # m
  ik_iterations: 3
  ik_damping_floor: 1.0e-5
  head_iterations: 2
  margin: 0.02         # m collision clearance
  refine: false        # optax refinement of the best candidates
grasp:                 # Phase 3 (joinjax.grasp.GraspConfig)
  n_directions: 64     # N approach directions (Fibonacci sphere)
  n_rolls: 4           # M rolls per direction
  n_seeds: 4           # IK seeds per candidate
  point_bucket: 4096   # close-range cloud padded / subsampled to this many points
  open_width: 0.10     # m
  virtual_joints: null  # null: the complement's own (RobotSpec.virtual_joints: [base_x] for the Stretch, [] for TIAGo)
  virtual_limits: null  # null: the complement's (the Stretch's base_x within [-0.3, 0.3] m)
  arm_collision: true  # filter 4: the complement's grasp_arm geoms (the Stretch's lift, arm, wrist) at q* and raised vs everything known (beyond the paper)
  pos_tol: 0.005       # m
  rot_tol: 0.05        # rad
