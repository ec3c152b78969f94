# The pipeline: capture -> ingest -> estimate -> fit friction / fit motor -> tune ->
# simulate -> trial -> report. Each stage is one `rwp` sub-command and lists exactly the
# params it reads, so changing one parameter reruns only what depends on it.
#
# rig.port: sim (the default) captures from the seeded virtual rig: repeatable. With a real
# serial port in rig.port, capture once and then `dvc freeze capture_drop capture_step` (and
# the trial stages) so that later `dvc repro` runs reuse the recordings (README, "A real rig").
stages:
  # ---- capture (pipeline/rig) ------------------------------------------------------------
  capture_drop:
    cmd: rwp capture drop --from-params --no-progress --out data/raw/pipeline/drop.csv
    deps:
      - pipeline/vrig/serve.py
      - pipeline/vrig/__init__.py
      - pipeline/vrig/bench.py
      - pipeline/vrig/pty.py
      - pipeline/vrig/python_firmware.py
      - pipeline/vrig/simavr_firmware.py
      - pipeline/recording.py
      - pipeline/rig
      - pipeline/model
      - pipeline/control
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/errors.py
      - pipeline/estimate
      - pipeline/io.py
      - pipeline/yamlio.py
    params:
      - rig.port
      - rig.engine
      - rig.speed
      - rig.seed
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
      - pipeline/vrig/serve.py
      - pipeline/vrig/__init__.py
      - pipeline/vrig/bench.py
      - pipeline/vrig/pty.py
      - pipeline/vrig/python_firmware.py
      - pipeline/vrig/simavr_firmware.py
      - pipeline/recording.py
      - pipeline/rig
      - pipeline/model
      - pipeline/control
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/errors.py
      - pipeline/estimate
      - pipeline/io.py
      - pipeline/yamlio.py
    params:
      - rig.port
      - rig.engine
      - rig.speed
      - rig.seed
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
      - pipeline/vrig/serve.py
      - pipeline/vrig/__init__.py
      - pipeline/recording.py
      - pipeline/rig/calibrate.py
      - pipeline/rig/calrecord.py
      - pipeline/rig/check.py
      - pipeline/rig/operator_commands.py
      - pipeline/rig/readout.py
      - pipeline/rig/locks.py
      - data/raw/pipeline/drop.csv
      - data/raw/pipeline/drop.meta.json
      - data/raw/pipeline/step.csv
      - data/raw/pipeline/step.meta.json
      - pipeline/rig/ingest.py
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/control
      - pipeline/errors.py
      - pipeline/estimate
      - pipeline/io.py
      - pipeline/model
      - pipeline/rig/__init__.py
      - pipeline/rig/capture.py
      - pipeline/rig/commands.py
      - pipeline/vrig/simavr_firmware.py
      - pipeline/rig/link.py
      - pipeline/rig/protocol.py
      - pipeline/vrig/pty.py
      - pipeline/rig/rawfile.py
      - pipeline/vrig/python_firmware.py
      - pipeline/vrig/bench.py
      - pipeline/yamlio.py
    outs:
      - data/processed/drop/drop.csv
      - data/processed/drop/drop.meta.json
      - data/processed/step/step.csv
      - data/processed/step/step.meta.json

  # ---- estimation (pipeline/estimate): process noise by maximum likelihood on the drop ---
  estimate_tune:
    cmd: rwp estimate tune data/processed/drop/drop.csv --out data/processed/estimator.json
    deps:
      - pipeline/recording.py
      - data/processed/drop/drop.csv
      - pipeline/estimate
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/control
      - pipeline/errors.py
      - pipeline/identify
      - pipeline/io.py
      - pipeline/model
      - pipeline/plotstyle.py
      - pipeline/sim
      - pipeline/yamlio.py
    params:
      - sensor
      - motor
      - control.rate_hz
    outs:
      - data/processed/estimator.json:
          cache: false

  estimate_gains:
    cmd: >-
      rwp estimate gains --overrides data/processed/estimator.json --set control.estimator=kalman_model
      --out data/processed/estimator_gains.json --header firmware/rwp/estimator_gains.h
    deps:
      - pipeline/recording.py
      - data/processed/estimator.json
      - pipeline/estimate
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/control
      - pipeline/errors.py
      - pipeline/identify
      - pipeline/io.py
      - pipeline/model
      - pipeline/plotstyle.py
      - pipeline/sim
      - pipeline/yamlio.py
    params:
      - estimate
      - sensor
      - control.rate_hz
      - plant
      - friction
      - sim.model
    outs:
      - data/processed/estimator_gains.json:
          cache: false
      - firmware/rwp/estimator_gains.h:
          cache: false

  estimate_eval:
    cmd: rwp estimate evaluate --overrides data/processed/estimator.json --out data/processed/estimate_eval.json
    deps:
      - pipeline/recording.py
      - data/processed/estimator.json
      - pipeline/estimate
      - pipeline/control
      - pipeline/sim
      - pipeline/model
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/errors.py
      - pipeline/identify
      - pipeline/io.py
      - pipeline/plotstyle.py
      - pipeline/yamlio.py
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

  # ---- identification (pipeline/identify) --------------------------------------------------
  fit_friction:
    cmd: rwp fit friction data/processed/drop/drop.csv --out data/processed/friction.json
    deps:
      - pipeline/recording.py
      - data/processed/drop/drop.csv
      - data/processed/drop/drop.meta.json
      - pipeline/identify
      - pipeline/model
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/control
      - pipeline/errors.py
      - pipeline/estimate
      - pipeline/io.py
      - pipeline/plotstyle.py
      - pipeline/sim
      - pipeline/yamlio.py
    params:
      - plant
      - friction
      - identify.friction
    outs:
      - data/processed/friction.json:
          cache: false

  fit_motor:
    cmd: rwp fit motor data/processed/step/step.csv --wheel 2 --out data/processed/motor.json
    deps:
      - pipeline/recording.py
      - data/processed/step/step.csv
      - data/processed/step/step.meta.json
      - pipeline/identify
      - pipeline/model
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/control
      - pipeline/errors.py
      - pipeline/estimate
      - pipeline/io.py
      - pipeline/plotstyle.py
      - pipeline/sim
      - pipeline/yamlio.py
    params:
      - plant
      - motor
      - identify.motor
      - identify.ra_measured
    outs:
      - data/processed/motor.json:
          cache: false

  # ---- retuning on the identified model (pipeline/tune) -----------------------------------
  tune:
    matrix:
      law: [pd, smc, pid]
      mode: [tuned, paper]
    cmd: >-
      rwp tune --controller ${item.law} --mode ${item.mode}
      --friction data/processed/friction.json --motor data/processed/motor.json
      --overrides data/processed/estimator.json --out data/processed/tune/${item.law}_${item.mode}.yaml
    deps:
      - data/processed/friction.json
      - data/processed/motor.json
      - data/processed/estimator.json
      - pipeline/tune
      - pipeline/estimate
      - pipeline/control
      - pipeline/sim
      - pipeline/model
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/errors.py
      - pipeline/identify
      - pipeline/io.py
      - pipeline/yamlio.py
    params:
      - plant
      - friction
      - motor
      - sensor
      - control.rate_hz
      - control.thdd
      - control.estimator
      - control.fd_cutoff_hz
      - control.allocation
      - control.weight
      - control.voltage_law
      - control.${item.law}
      - control.rest
      - sim
      - estimate
      - tune
    outs:
      - data/processed/tune/${item.law}_${item.mode}.yaml:
          cache: false

  # ---- simulation (pipeline/sim) on the identified model ----------------------------------
  simulate:        # the paper's gains, ideal sensing: the numerical curves of Figs. 5-8
    cmd: >-
      rwp simulate --controller smc --controller pd --controller pid --out-dir data/processed/sim/ideal
      --friction data/processed/friction.json --motor data/processed/motor.json
    deps:
      - pipeline/recording.py
      - data/processed/friction.json
      - data/processed/motor.json
      - pipeline/model
      - pipeline/control
      - pipeline/sim
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/errors.py
      - pipeline/estimate
      - pipeline/identify
      - pipeline/io.py
      - pipeline/rig
      - pipeline/tune
      - pipeline/yamlio.py
    params:
      - plant
      - friction
      - motor
      - sensor
      - control
      - sim
    outs:
      - data/processed/sim/ideal

  simulate_published:   # the rig's sensing (ADC, 500 Hz) with the paper's gains and raw finite differences
    cmd: >-
      rwp simulate --controller smc --controller pd --controller pid --sensing adc
      --friction data/processed/friction.json --motor data/processed/motor.json
      --out-dir data/processed/sim/published
    deps:
      - pipeline/recording.py
      - data/processed/friction.json
      - data/processed/motor.json
      - pipeline/model
      - pipeline/control
      - pipeline/sim
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/errors.py
      - pipeline/estimate
      - pipeline/identify
      - pipeline/io.py
      - pipeline/rig
      - pipeline/tune
      - pipeline/yamlio.py
    params:
      - plant
      - friction
      - motor
      - sensor
      - control
      - sim
    outs:
      - data/processed/sim/published

  simulate_rig:   # the rig's sensing: paper gains + tuned estimator (paper), tuned gains + estimator (tuned)
    matrix:
      set: [paper, tuned]
    cmd: >-
      rwp simulate --controller smc --controller pd --controller pid --sensing adc
      --friction data/processed/friction.json --motor data/processed/motor.json
      --overrides data/processed/estimator.json --overrides data/processed/tune/{law}_${item.set}.yaml
      --out-dir data/processed/sim/${item.set}
    deps:
      - pipeline/recording.py
      - data/processed/friction.json
      - data/processed/motor.json
      - data/processed/estimator.json
      - data/processed/tune/pd_${item.set}.yaml
      - data/processed/tune/smc_${item.set}.yaml
      - data/processed/tune/pid_${item.set}.yaml
      - pipeline/model
      - pipeline/control
      - pipeline/sim
      - pipeline/estimate
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/errors.py
      - pipeline/identify
      - pipeline/io.py
      - pipeline/rig
      - pipeline/tune
      - pipeline/yamlio.py
    params:
      - plant
      - friction
      - motor
      - sensor
      - control
      - sim
      - estimate
    outs:
      - data/processed/sim/${item.set}

  # the trials' like-for-like partners: hold + scatter, the ADC noise the drop fit found, scored on the
  # measured angle at the control rate by the trials' own metric code (pipeline/sim/as_trial.py)
  simulate_as_trial_published:
    cmd: >-
      rwp simulate --controller smc --controller pd --controller pid --as-trial 32
      --friction data/processed/friction.json --motor data/processed/motor.json
      --out-dir data/processed/sim_as_trial/published
    deps:
      - pipeline/recording.py
      - data/processed/friction.json
      - data/processed/motor.json
      - pipeline/model
      - pipeline/control
      - pipeline/sim
      - pipeline/rig/trial.py
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/errors.py
      - pipeline/estimate
      - pipeline/identify
      - pipeline/io.py
      - pipeline/rig/__init__.py
      - pipeline/tune
      - pipeline/yamlio.py
    params:
      - plant
      - friction
      - motor
      - sensor
      - control
      - sim
      - estimate
      - rig.trial
      - virtual_rig.operator
    outs:
      - data/processed/sim_as_trial/published:
          cache: false

  simulate_as_trial_tuned:
    cmd: >-
      rwp simulate --controller smc --controller pd --controller pid --as-trial 32
      --friction data/processed/friction.json --motor data/processed/motor.json
      --overrides data/processed/estimator.json --overrides data/processed/tune/{law}_tuned.yaml
      --out-dir data/processed/sim_as_trial/tuned
    deps:
      - pipeline/recording.py
      - data/processed/friction.json
      - data/processed/motor.json
      - data/processed/estimator.json
      - data/processed/tune/pd_tuned.yaml
      - data/processed/tune/smc_tuned.yaml
      - data/processed/tune/pid_tuned.yaml
      - pipeline/model
      - pipeline/control
      - pipeline/sim
      - pipeline/estimate
      - pipeline/rig/trial.py
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/errors.py
      - pipeline/identify
      - pipeline/io.py
      - pipeline/rig/__init__.py
      - pipeline/tune
      - pipeline/yamlio.py
    params:
      - plant
      - friction
      - motor
      - sensor
      - control
      - sim
      - estimate
      - rig.trial
      - virtual_rig.operator
    outs:
      - data/processed/sim_as_trial/tuned:
          cache: false

  # the retuned laws on the previous fit's model (params.yaml report.previous_fit): the report's
  # re-fit section sets their indices beside the new model's (sim/tuned)
  simulate_previous_fit:
    cmd: >-
      rwp simulate --controller smc --controller pd --controller pid --sensing adc
      --friction ${report.previous_fit.friction} --motor ${report.previous_fit.motor}
      --overrides data/processed/estimator.json --overrides data/processed/tune/{law}_tuned.yaml
      --out-dir data/processed/sim_previous_fit
    deps:
      - pipeline/recording.py
      - ${report.previous_fit.friction}
      - ${report.previous_fit.motor}
      - data/processed/estimator.json
      - data/processed/tune/pd_tuned.yaml
      - data/processed/tune/smc_tuned.yaml
      - data/processed/tune/pid_tuned.yaml
      - pipeline/model
      - pipeline/control
      - pipeline/sim
      - pipeline/estimate
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/errors.py
      - pipeline/identify
      - pipeline/io.py
      - pipeline/rig
      - pipeline/tune
      - pipeline/yamlio.py
    params:
      - plant
      - friction
      - motor
      - sensor
      - control
      - sim
      - estimate
    outs:
      - data/processed/sim_previous_fit

  # ---- trials through the rig protocol (virtual rig by default) ---------------------------
  trial_published:   # the paper's gains and its raw finite differences
    matrix:
      law: [smc, pd, pid]
    cmd: >-
      rwp trial --controller ${item.law} --label published --repeats 3 --no-progress
      --friction data/processed/friction.json --motor data/processed/motor.json
      --raw-dir data/raw/pipeline/trial/published_${item.law}
      --processed-dir data/processed/trial/published_${item.law}
      --out data/processed/trial/published_${item.law}.json
    deps:
      - pipeline/vrig/serve.py
      - pipeline/vrig/__init__.py
      - pipeline/vrig/bench.py
      - pipeline/vrig/pty.py
      - pipeline/vrig/python_firmware.py
      - pipeline/vrig/simavr_firmware.py
      - pipeline/recording.py
      - data/processed/friction.json
      - data/processed/motor.json
      - pipeline/rig
      - pipeline/control
      - pipeline/model
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/errors.py
      - pipeline/estimate
      - pipeline/identify
      - pipeline/io.py
      - pipeline/sim
      - pipeline/tune
      - pipeline/yamlio.py
    params:
      - rig.port
      - rig.engine
      - rig.speed
      - rig.seed
      - rig.trial
      - virtual_rig
      - plant
      - friction
      - motor
      - sensor
      - control.rate_hz
      - control.thdd
      - control.estimator
      - control.fd_cutoff_hz
      - control.allocation
      - control.weight
      - control.voltage_law
      - control.${item.law}
      - control.rest
      - sim.dt
      - sim.settle_band_deg
      - sim.recovery_s
    outs:
      - data/raw/pipeline/trial/published_${item.law}
      - data/processed/trial/published_${item.law}
      - data/processed/trial/published_${item.law}.json:
          cache: false

  trial_tuned:   # the tuned gains and estimator, as a re-flashed rig would run them
    matrix:
      law: [smc, pd, pid]
    cmd: >-
      rwp trial --controller ${item.law} --label tuned --repeats 3 --no-progress
      --friction data/processed/friction.json --motor data/processed/motor.json
      --overrides data/processed/estimator.json --gains data/processed/tune/${item.law}_tuned.yaml
      --raw-dir data/raw/pipeline/trial/tuned_${item.law}
      --processed-dir data/processed/trial/tuned_${item.law}
      --out data/processed/trial/tuned_${item.law}.json
    deps:
      - pipeline/vrig/serve.py
      - pipeline/vrig/__init__.py
      - pipeline/vrig/bench.py
      - pipeline/vrig/pty.py
      - pipeline/vrig/python_firmware.py
      - pipeline/vrig/simavr_firmware.py
      - pipeline/recording.py
      - data/processed/friction.json
      - data/processed/motor.json
      - data/processed/estimator.json
      - data/processed/tune/${item.law}_tuned.yaml
      - pipeline/rig
      - pipeline/control
      - pipeline/model
      - pipeline/estimate
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/errors.py
      - pipeline/identify
      - pipeline/io.py
      - pipeline/sim
      - pipeline/tune
      - pipeline/yamlio.py
    params:
      - rig.port
      - rig.engine
      - rig.speed
      - rig.seed
      - rig.trial
      - virtual_rig
      - plant
      - friction
      - motor
      - sensor
      - control.rate_hz
      - control.thdd
      - control.estimator
      - control.fd_cutoff_hz
      - control.allocation
      - control.weight
      - control.voltage_law
      - control.${item.law}
      - control.rest
      - estimate
      - sim.dt
      - sim.settle_band_deg
      - sim.recovery_s
    outs:
      - data/raw/pipeline/trial/tuned_${item.law}
      - data/processed/trial/tuned_${item.law}
      - data/processed/trial/tuned_${item.law}.json:
          cache: false

  # ---- the compiled firmware on a simulated ATmega328P (simavr; firmware/install-deps.sh) --
  # Measured where avr-gcc and simavr are on PATH; elsewhere the committed measurement (git-tracked,
  # persisted) is kept, marked as an older build's when the firmware's sources changed since.
  firmware_timing:
    cmd: python benchmarks/firmware_timing.py --out data/processed/firmware_timing.json
    deps:
      - pipeline/vrig/__init__.py
      - pipeline/rig/calrecord.py
      - pipeline/rig/locks.py
      - firmware/rwp
      - firmware/simavr
      - firmware/Makefile
      - pipeline/vrig/simavr_firmware.py
      - pipeline/rig/firmware_header.py
      - benchmarks/bench_firmware.py
      - benchmarks/firmware_timing.py
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/control
      - pipeline/errors.py
      - pipeline/estimate
      - pipeline/io.py
      - pipeline/model
      - pipeline/rig/__init__.py
      - pipeline/rig/capture.py
      - pipeline/vrig/scripted_host.py
      - pipeline/rig/link.py
      - pipeline/rig/protocol.py
      - pipeline/vrig/pty.py
      - pipeline/rig/rawfile.py
      - pipeline/vrig/python_firmware.py
      - pipeline/vrig/bench.py
      - pipeline/yamlio.py
    params:              # generated_params.h (the firmware's constants) is made from these
      - plant
      - friction
      - motor
      - sensor
      - control
    outs:
      - data/processed/firmware_timing.json:
          cache: false
          persist: true

  # ---- what the report shows that is computed, each by the package that owns it -----------
  model_evidence:
    cmd: rwp model evidence --out-dir data/processed/report_inputs/model
    deps:
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/errors.py
      - pipeline/io.py
      - pipeline/yamlio.py
      - pipeline/model
    params:            # the errata evidence, the virtual rig's truth and the values the report quotes
      - plant
      - friction
      - motor
      - sensor
      - control
      - sim
      - virtual_rig
      - rig.trial
    outs:
      - data/processed/report_inputs/model

  estimate_smooth:
    cmd: >-
      rwp estimate smooth data/processed/trial/published_smc.json data/processed/trial/tuned_smc.json
      --overrides data/processed/estimator.json --out-dir data/processed/report_inputs/smoothed
    deps:
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/control/__init__.py
      - pipeline/control/allocation.py
      - pipeline/control/controller.py
      - pipeline/control/laws.py
      - pipeline/control/voltage.py
      - pipeline/errors.py
      - pipeline/identify/__init__.py
      - pipeline/identify/recording.py
      - pipeline/io.py
      - pipeline/model/__init__.py
      - pipeline/model/params.py
      - pipeline/model/plant.py
      - pipeline/model/sensor.py
      - pipeline/plotstyle.py
      - pipeline/sim/__init__.py
      - pipeline/sim/core.py
      - pipeline/sim/runner.py
      - pipeline/yamlio.py
      - data/processed/estimator.json
      - data/processed/trial/published_smc.json
      - data/processed/trial/tuned_smc.json
      - data/processed/trial/published_smc
      - data/processed/trial/tuned_smc
      - pipeline/estimate
    params:
      - sensor
      - estimate
    outs:
      - data/processed/report_inputs/smoothed

  estimate_figure:
    cmd: >-
      rwp estimate figure --overrides data/processed/estimator.json
      --out-dir data/processed/report_inputs/estimate_figure
    deps:
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/control/__init__.py
      - pipeline/control/allocation.py
      - pipeline/control/controller.py
      - pipeline/control/laws.py
      - pipeline/control/voltage.py
      - pipeline/errors.py
      - pipeline/identify/__init__.py
      - pipeline/identify/recording.py
      - pipeline/io.py
      - pipeline/model/__init__.py
      - pipeline/model/params.py
      - pipeline/model/plant.py
      - pipeline/model/sensor.py
      - pipeline/plotstyle.py
      - pipeline/sim/__init__.py
      - pipeline/sim/core.py
      - pipeline/sim/runner.py
      - pipeline/yamlio.py
      - data/processed/estimator.json
      - pipeline/estimate
    params:
      - plant
      - friction
      - motor
      - sensor
      - control
      - sim
      - estimate
    outs:
      - data/processed/report_inputs/estimate_figure

  fit_figures:
    cmd: >-
      rwp fit figures --friction data/processed/friction.json --motor data/processed/motor.json
      --out-dir data/processed/report_inputs/fit_figures
    deps:
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/cli.py
      - pipeline/cliutil.py
      - pipeline/control/__init__.py
      - pipeline/control/allocation.py
      - pipeline/control/controller.py
      - pipeline/control/laws.py
      - pipeline/control/voltage.py
      - pipeline/errors.py
      - pipeline/estimate/__init__.py
      - pipeline/estimate/loop.py
      - pipeline/estimate/models.py
      - pipeline/io.py
      - pipeline/model/__init__.py
      - pipeline/model/motor.py
      - pipeline/model/params.py
      - pipeline/model/plant.py
      - pipeline/model/sensor.py
      - pipeline/plotstyle.py
      - pipeline/sim/__init__.py
      - pipeline/sim/core.py
      - pipeline/sim/runner.py
      - pipeline/yamlio.py
      - data/processed/friction.json
      - data/processed/motor.json
      - data/processed/drop/drop.csv
      - data/processed/drop/drop.meta.json
      - data/processed/step/step.csv
      - data/processed/step/step.meta.json
      - pipeline/identify
    outs:
      - data/processed/report_inputs/fit_figures

  # ---- the report (pipeline/report): reads files only -------------------------------------
  report:
    cmd: >-
      rwp report --sim-root data/processed/sim --trial-dir data/processed/trial --tune-dir data/processed/tune
      --as-trial-dir data/processed/sim_as_trial
      --friction data/processed/friction.json --motor data/processed/motor.json
      --estimate-eval data/processed/estimate_eval.json --overrides data/processed/estimator.json
      --raw-meta data/raw/pipeline/drop.meta.json --raw-meta data/raw/pipeline/step.meta.json
      --firmware-timing data/processed/firmware_timing.json --out reports
      --previous-sim-dir data/processed/sim_previous_fit
      --model-evidence data/processed/report_inputs/model --smoothed data/processed/report_inputs/smoothed
      --estimate-figure data/processed/report_inputs/estimate_figure
      --fit-figures data/processed/report_inputs/fit_figures
    deps:
      - pipeline/vrig/__init__.py
      - pipeline/recording.py
      - pipeline/rig/calrecord.py
      - pipeline/_jitcache.py
      - pipeline/cliutil.py
      - pipeline/model/__init__.py
      - pipeline/model/params.py
      - data/processed/sim/ideal
      - data/processed/sim/published
      - data/processed/sim/paper
      - data/processed/sim/tuned
      - data/processed/sim_as_trial/published
      - data/processed/sim_as_trial/tuned
      - data/processed/trial/published_smc.json
      - data/processed/trial/published_pd.json
      - data/processed/trial/published_pid.json
      - data/processed/trial/tuned_smc.json
      - data/processed/trial/tuned_pd.json
      - data/processed/trial/tuned_pid.json
      - data/processed/trial/published_smc
      - data/processed/trial/published_pd
      - data/processed/trial/published_pid
      - data/processed/trial/tuned_smc
      - data/processed/trial/tuned_pd
      - data/processed/trial/tuned_pid
      - data/processed/tune/pd_tuned.yaml
      - data/processed/tune/smc_tuned.yaml
      - data/processed/tune/pid_tuned.yaml
      - data/processed/tune/pd_paper.yaml
      - data/processed/tune/smc_paper.yaml
      - data/processed/tune/pid_paper.yaml
      - data/processed/friction.json
      - data/processed/motor.json
      - data/processed/estimator.json
      - data/processed/estimate_eval.json
      - data/processed/step/step.csv     # the motor step band figure
      - data/raw/pipeline/drop.meta.json
      - data/raw/pipeline/step.meta.json
      - data/processed/firmware_timing.json
      - data/processed/sim_previous_fit
      - data/processed/report_inputs/model
      - data/processed/report_inputs/smoothed
      - data/processed/report_inputs/estimate_figure
      - data/processed/report_inputs/fit_figures
      - pipeline/report
      - pipeline/plotstyle.py
      - pipeline/__init__.py
      - pipeline/cli.py
      - pipeline/errors.py
      - pipeline/io.py
      - pipeline/rig/__init__.py
      - pipeline/rig/protocol.py
      - pipeline/vrig/pty.py
      - pipeline/vrig/python_firmware.py
      - pipeline/vrig/bench.py     # the virtual rig's truth, which the identification is checked against
      - pipeline/yamlio.py
    params:
      - report           # report.previous_fit
    outs:              # git-tracked, so the repository shows the report
      - reports/tables:
          cache: false
      - reports/report.md:
          cache: false
      - reports/report.html:
          cache: false
      - reports/report.pdf:
          cache: false
    metrics:
      - reports/metrics.json:
          cache: false
    plots:
      - reports/figures:
          cache: false
