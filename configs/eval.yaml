# `joinjax eval`: the simulated evaluation (joinjax.evaluation; see experiments/README.md).
#   joinjax eval scene=pour method=join seed=0 n_seeds=5            one job, five trials
#   joinjax eval -m method=join,anygrasp_standin scene=box_lift,pour seed='range(0,10)'
#   joinjax eval -m experiment=paper_table                          a predefined sweep
#   joinjax eval robots.anchor=jaco2 robots.complement=tiago        another pair of robots
# A Hydra job runs the trials seed .. seed + n_seeds - 1 of one configuration; every finished
# trial is a row file under results_dir/rows, skipped when run again (resume).
defaults:
  - scene: pour
  - planner: default
  - method: join
  - noise: default     # robustness axes (joinjax.evaluation.noise.NoiseConfig, stored from the dataclass):
                        # noise.angle_deg, pixel_std, depth_std, hole_fraction, hole_size
  - robots: default     # robots.anchor / robots.complement (configs/robots/default.yaml)
  - _self_
  - experiment: null
  - override hydra/launcher: local      # hydra-joblib-launcher (configs/hydra/launcher/local.yaml); slurm: submitit
  - override hydra/job_logging: joinjax  # the log file gets INFO; the terminal warnings only
  - override hydra/help: eval
  - override hydra/hydra_logging: joinjax    # Hydra's own messages on stderr

seed: 0                # first scene seed of this job
n_seeds: 1             # trials of this job: seeds seed .. seed + n_seeds - 1 (one compiled planner)
weights: null          # [w_d, w_oee, w_obase]: overrides method.weights
simplex_step: 0.05     # the weight simplex grid (231 points at 0.05) ...
simplex_index: null    # ... and the point of it to use: overrides weights (sweep range(0,231))
execution: {}          # joinjax.evaluation.execution.ExecutionConfig fields, e.g. {standoffs: [0.1]} (task extents: the scene's task_motion block)
adjustment: true       # measure the grasp adjustment (executes alternatives until one succeeds)
max_adjust_candidates: 64
x64: false

sweep: default                             # names the results folder and the row's `sweep` column
results_root: experiments/results
results_dir: ${results_root}/${sweep}
resume: true                               # skip trials whose row exists

hydra:
  job:
    name: eval         # the log file: <run dir>/eval.log
    chdir: false
  run:
    dir: outputs/eval/${sweep}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: outputs/eval/${sweep}/multirun_${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  callbacks:
    progress:   # a bar over the sweep's trials (on a terminal), fed by the row files
      _target_: joinjax.evaluation.cli.SweepProgress
    collect:
      _target_: joinjax.evaluation.callbacks.CollectResults
