# @package hydra.hydra_logging
# Hydra's own messages ("Launching 4 jobs locally", "#0 : scene=pour ...") go to stderr, so
# stdout carries the command's results only.
version: 1
formatters:
  simple:
    format: "[%(asctime)s][HYDRA] %(message)s"
handlers:
  console:
    class: joinjax._quiet.StderrHandler  # the current sys.stderr at every record
    formatter: simple
root:
  level: INFO
  handlers: [console]
disable_existing_loggers: false
