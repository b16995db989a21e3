# JOIN with task-motion awareness (beyond the paper; issue 11 item 2): Phase 3 rolls the scene's
# declared task motion forward from every feasible q* (K resolved-rate waypoints through the same
# Jacobian, inside the same jitted call) and removes the grasps whose rollout leaves the joint
# limits or drives the base into an obstacle; when no grasp survives at the best base pose, the
# next ranked poses are tried (base_fallbacks). Everything else as `join`.
defaults:  # every MethodConfig field at its default (stored from the dataclass), then this file's
  - /joinjax/method@_here_: defaults
  - _self_
name: join_plus
base: join
grasp: join
weights: [0.30, 0.35, 0.35]
base_fallbacks: 7
planner:
  grasp:
    rollout: true
