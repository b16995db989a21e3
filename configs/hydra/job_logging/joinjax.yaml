# @package hydra.job_logging
# joinjax's job logging: the run's log file (<run dir>/<command>.log) gets INFO and up; the
# terminal only warnings and errors, on stderr, so stdout carries the command's results alone.
version: 1
formatters:
  simple:
    format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
  brief:
    format: '%(name)s: %(levelname)s: %(message)s'
handlers:
  console:
    class: joinjax._quiet.StderrHandler  # the current sys.stderr at every record
    formatter: brief
    level: WARNING
  file:
    class: logging.FileHandler
    formatter: simple
    filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
root:
  level: INFO
  handlers: [console, file]
loggers:
  jax:
    level: WARNING
  absl:
    level: WARNING
disable_existing_loggers: false
