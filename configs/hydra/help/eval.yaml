# @package hydra.help
# `joinjax eval --help`: a short usage and the common overrides first, then the whole config.
app_name: joinjax eval
header: |
  usage: joinjax eval [key=value ...]          one job: trials of seeds seed .. seed+n_seeds-1
         joinjax eval -m key=a,b [...]          a sweep (joblib workers; hydra/launcher=slurm)

  Runs simulated evaluation trials; each finished trial is a row file under results_dir/rows
  (skipped when run again: resume=true), merged into results_dir/trials.parquet.

  Common overrides:
    scene=pour method=join seed=0 n_seeds=5     what one job runs (options below)
    --config-dir DIR scene=NAME                 a scene file of your own: DIR/scene/NAME.yaml
    -m experiment=paper_table                   a predefined sweep (configs/experiment)
    -m method=join,anygrasp_standin scene=box_lift,pour seed='range(0,10)'
    weights=[0.5,0.25,0.25] | simplex_index=7   the Phase 2 weights
    noise.angle_deg=20 noise.depth_std=0.01     robustness axes
    results_root=DIR sweep=NAME                 where rows go: DIR/NAME
    hydra.launcher.n_jobs=8                     worker processes of a sweep
    hydra/launcher=slurm hydra.launcher.partition=cpu   a SLURM cluster (pip install 'joinjax[slurm]')
footer: |
  Every value above can be overridden as key=value. Errors are one line on stderr (exit 2);
  HYDRA_FULL_ERROR=1 shows the full traceback. --hydra-help lists Hydra's own flags.
template: |
  ${hydra.help.header}
  == Config groups (group=option) ==
  $APP_CONFIG_GROUPS

  == Config ==
  $CONFIG

  ${hydra.help.footer}
