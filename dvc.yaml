# The pipeline. Each stage is one `rwp` sub-command and lists exactly the
# params it reads, so changing one parameter reruns only what depends on it.
stages:
  # --- identification (issue 3) -------------------------------------------------------------
  # `rwp synth` simulates drop tests and motor steps from the truth in params.yaml's synth
  # section (friction and motor values that are not the paper's); the fits read them. To fit
  # captured recordings instead, point fit_friction / fit_motor at the ingest stage's CSVs.
  synth:
    cmd: rwp synth --out-dir data/raw/synth
    deps:
      - pipeline/identify/synth.py
      - pipeline/identify/config.py
      - pipeline/model
      - pipeline/sim
    params:
      - plant
      - motor
      - sensor
      - sim
      - synth
    outs:
      - data/raw/synth

  fit_friction:
    cmd: >-
      rwp fit friction data/raw/synth/drop_1.csv data/raw/synth/drop_2.csv
      data/raw/synth/drop_3.csv --out data/processed/friction.json
    deps:
      - data/raw/synth
      - pipeline/identify
      - pipeline/model
    params:
      - plant
      - friction
      - identify.friction
    outs:
      - data/processed/friction.json:
          cache: false

  fit_motor:
    cmd: >-
      rwp fit motor data/raw/synth/step_1.csv data/raw/synth/step_2.csv --wheel 2
      --out data/processed/motor.json
    deps:
      - data/raw/synth
      - pipeline/identify
      - pipeline/model
    params:
      - plant
      - motor
      - identify.motor
      - identify.ra_measured
    outs:
      - data/processed/motor.json:
          cache: false

  simulate:
    cmd: >-
      rwp simulate --controller smc --controller pd --controller pid --out-dir data/processed/sim
      --friction data/processed/friction.json --motor data/processed/motor.json
    deps:
      - pipeline/model
      - pipeline/control
      - pipeline/sim
      - pipeline/identify/apply.py
      - pipeline/tune/identified.py
      - data/processed/friction.json
      - data/processed/motor.json
    params:
      - plant
      - friction
      - motor
      - sensor
      - control
      - sim
    outs:
      - data/processed/sim

  firmware_timing:
    # the compiled firmware on a simulated ATmega328P (simavr; firmware/install-deps.sh)
    cmd: make -C firmware sim && python benchmarks/bench_firmware.py --out data/processed/firmware_timing.json
    deps:
      - firmware/rwp
      - firmware/simavr
      - pipeline/rig/firmware_engine.py
      - benchmarks/bench_firmware.py
    params:              # generated_params.h (the firmware's constants) is made from these
      - plant
      - friction
      - motor
      - sensor
      - control
    outs:
      - data/processed/firmware_timing.json

  report:
    cmd: >-
      rwp report --sim-dir data/processed/sim --out reports
      --friction data/processed/friction.json --motor data/processed/motor.json
      --firmware-timing data/processed/firmware_timing.json
    deps:
      - data/processed/sim
      - data/processed/firmware_timing.json
      - pipeline/report
      - pipeline/identify/report_section.py
      - pipeline/identify/figures.py
      - data/processed/friction.json
      - data/processed/motor.json
      - data/raw/synth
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

  # --- state estimation (issue 4). `estimate_tune` gives the intensities that params.yaml's
  # `estimate:` section holds (copy `params_yaml.estimate` of its output there); the other
  # stages read params.yaml.
  estimate_tune:
    cmd: rwp estimate tune --virtual-drop 90 --out data/processed/estimator.json
    deps:
      - pipeline/estimate
      - pipeline/sim
      - pipeline/model
    params:
      - plant
      - friction
      - motor
      - sensor
      - control.rate_hz
      - sim.dt
    outs:
      - data/processed/estimator.json:
          cache: false

  estimate_gains:
    cmd: rwp estimate gains --out data/processed/estimator_gains.json --header firmware/rwp/estimator_gains.h
    deps:
      - pipeline/estimate
    params:
      - estimate
      - sensor
      - control.rate_hz
      - control.estimator
      - plant
      - friction
      - sim.model
    outs:
      - data/processed/estimator_gains.json:
          cache: false
      - firmware/rwp/estimator_gains.h:
          cache: false

  estimate_eval:
    cmd: rwp estimate evaluate --out data/processed/estimate_eval.json
    deps:
      - pipeline/estimate
      - pipeline/control
      - pipeline/sim
      - pipeline/model
    params:
      - plant
      - friction
      - motor
      - sensor
      - control
      - sim
      - estimate
    metrics:
      - data/processed/estimate_eval.json:
          cache: false

  estimate_figure:
    cmd: rwp estimate figure --out-dir reports/estimate
    deps:
      - pipeline/estimate
      - pipeline/sim
    params:
      - plant
      - friction
      - motor
      - sensor
      - control
      - sim
      - estimate
    plots:
      - reports/estimate/estimate_theta_dot.png:
          cache: false
      - reports/estimate/estimate_theta_dot.pdf:
          cache: false

  # ---- rig capture (pipeline/rig): rig.port sim = the seeded virtual rig (repeatable);
  # a serial port records a new hardware file under data/raw/<kind>/ (never overwritten)
  # and hands the stage a copy, or copies rig.<kind>.file without capturing again.
  capture_drop:
    cmd: rwp capture drop --from-params --no-progress --out data/raw/pipeline/drop.csv
    deps:
      - pipeline/rig
      - pipeline/model
      - pipeline/control
    params:
      - rig.port
      - rig.speed
      - rig.seed
      - rig.engine
      - rig.drop
      - virtual_rig
      - plant
      - friction
      - motor
      - sensor
      - control.rate_hz
      - sim.dt
    outs:
      - data/raw/pipeline/drop.csv
      - data/raw/pipeline/drop.meta.json

  capture_step:
    cmd: rwp capture step --from-params --no-progress --out data/raw/pipeline/step.csv
    deps:
      - pipeline/rig
      - pipeline/model
      - pipeline/control
    params:
      - rig.port
      - rig.speed
      - rig.seed
      - rig.engine
      - rig.step
      - virtual_rig
      - plant
      - friction
      - motor
      - sensor
      - control.rate_hz
      - sim.dt
    outs:
      - data/raw/pipeline/step.csv
      - data/raw/pipeline/step.meta.json

  ingest:
    cmd: rwp ingest data/raw/pipeline/drop.csv data/raw/pipeline/step.csv --processed-root data/processed
    deps:
      - data/raw/pipeline/drop.csv
      - data/raw/pipeline/drop.meta.json
      - data/raw/pipeline/step.csv
      - data/raw/pipeline/step.meta.json
      - pipeline/rig/ingest.py
    outs:
      - data/processed/drop/drop.csv
      - data/processed/drop/drop.meta.json
      - data/processed/step/step.csv
      - data/processed/step/step.meta.json
