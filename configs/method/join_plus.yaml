# JOIN with Phase 3's task-motion rollout (issue 11 item 2): as join, plus planner.grasp.rollout
# = true (the lead developer adds the planner switch and sets it here).
name: join_plus
base: join
grasp: join
weights: [0.30, 0.35, 0.35]
