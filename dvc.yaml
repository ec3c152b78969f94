# The pipeline. Each stage is one `rwp` sub-command and lists exactly the
# params it reads, so changing one parameter reruns only what depends on it.
stages:
  simulate:
    cmd: rwp simulate --controller smc --controller pd --controller pid --out-dir data/processed/sim
    deps:
      - pipeline/model
      - pipeline/control
      - pipeline/sim
    params:
      - plant
      - friction
      - motor
      - sensor
      - control
      - sim
    outs:
      - data/processed/sim

  report:
    cmd: rwp report --sim-dir data/processed/sim --out reports
    deps:
      - data/processed/sim
      - pipeline/report
    outs:
      - reports/tables
      - reports/report.md
      - reports/report.html
    metrics:
      - reports/metrics.json:
          cache: false
    plots:
      - reports/figures:
          cache: false
