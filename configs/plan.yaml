# `joinjax plan` (and `make demo`): plan one simulated scene end to end.
#   joinjax plan scene=stir_pot seed=3 planner.base_pose.weights=[0.5,0.25,0.25]
defaults:
  - scene: pour
  - planner: default
  - robots: default
  - _self_
  - override hydra/job_logging: joinjax   # the log file gets INFO; the terminal warnings only
  - override hydra/help: plan
  - override hydra/hydra_logging: joinjax    # Hydra's own messages on stderr

seed: 0              # the scene's variation seed (object placement, anchor grasp, summon pose)
annotator: oracle    # oracle (the scene's ground truth) | replay (annotator_dir=...) | gemini
annotator_dir: null  # recorded replies for annotator=replay
x64: false           # plan in float64
out: plan.json       # written into the run directory (hydra.run.dir)
viz: none            # none | rrd (plan.rrd in the run directory) | spawn (the rerun viewer)

hydra:
  run:
    dir: outputs/plan/${now:%Y-%m-%d_%H-%M-%S}_${scene.name}_seed${seed}
  job:
    name: plan       # the log file: <run dir>/plan.log
    chdir: false
