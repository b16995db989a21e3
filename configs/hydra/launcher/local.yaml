# @package hydra.launcher
# The default launcher of `joinjax eval -m`: hydra-joblib-launcher, local worker processes
# (loky). Workers live for the whole multirun, so each compiles its planner once and reuses it
# for every job it gets. Override the count with hydra.launcher.n_jobs=8.
defaults:
  - joblib

n_jobs: 2
verbose: 10          # joblib prints "Done k out of n | elapsed" as jobs finish (the sweep's progress)
