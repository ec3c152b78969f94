# The pipeline: capture -> ingest -> estimate -> fit friction / fit motor -> tune ->
# simulate -> trial -> report. Each stage is one `rwp` sub-command (or several: `rwp batch`) and
# lists exactly the params it reads, so changing one parameter reruns only what depends on it.
#
# rig.port: sim (the default) captures from the seeded virtual rig: repeatable. With a real
# serial port in rig.port, capture once and then `dvc freeze capture trials` so that later `dvc
# repro` runs reuse the recordings (README, "A real rig").
#
# Stages are few and full: DVC runs one at a time and each pays a Python start-up and DVC's own
# step (about 2 s and 1.5-2.5 s), so commands that change together share one `rwp batch` stage,
# spread over the cores (its lines are given longest first, measured: a long one started last
# would run alone at the end). What a group costs is written above it: a change that reaches one
# of its commands reruns all of them.
stages:
  # ---- capture (pipeline/rig) ------------------------------------------------------------
  # the drop test and the motor step: on the virtual rig side by side, on a real one in turn (one port,
  # one operator); a change of rig.drop recaptures the step too (one stage: one start-up)
  capture:
    cmd: >-
      rwp batch
      "capture drop --from-params --no-progress --out data/raw/pipeline/drop.csv"
      "capture step --from-params --no-progress --out data/raw/pipeline/step.csv"
    deps:
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/atomic_files.py
      - pipeline/batch.py
      - pipeline/cli.py
      - pipeline/control
      - pipeline/errors.py
      - pipeline/estimate/__init__.py
      - pipeline/estimate/gains.py
      - pipeline/estimate/loop.py
      - pipeline/estimate/models.py
      - pipeline/model/__init__.py
      - pipeline/model/fit_overrides.py
      - pipeline/model/linear.py
      - pipeline/model/params.py
      - pipeline/model/plant.py
      - pipeline/model/sensor.py
      - pipeline/precision.py
      - pipeline/recording.py
      - pipeline/rig/__init__.py
      - pipeline/rig/calibrate.py
      - pipeline/rig/calrecord.py
      - pipeline/rig/capture.py
      - pipeline/rig/check.py
      - pipeline/rig/foreign.py
      - pipeline/rig/ingest.py
      - pipeline/rig/link.py
      - pipeline/rig/locks.py
      - pipeline/rig/protocol.py
      - pipeline/rig/rawfile.py
      - pipeline/rig/readout.py
      - pipeline/stages/__init__.py
      - pipeline/stages/common.py
      - pipeline/stages/operator.py
      - pipeline/stages/rig_command.py
      - pipeline/stages/rig_port.py
      - pipeline/vrig/__init__.py
      - pipeline/vrig/bench.py
      - pipeline/vrig/pty.py
      - pipeline/vrig/python_firmware.py
      - pipeline/vrig/serve.py
      - pipeline/vrig/simavr_firmware.py
      - pipeline/vrig/transport.py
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
      - rig.step
    outs:
      - data/raw/pipeline/drop.csv
      - data/raw/pipeline/drop.meta.json
      - data/raw/pipeline/step.csv
      - data/raw/pipeline/step.meta.json

  # the raw captures ingested (data/processed/{drop,step}), then the drop's process noise (the
  # estimator) and the friction and motor fits: three independent fits of the new captures (one
  # stage, one start-up: the ingest is cheap and every change it sees reaches the fits anyway)
  identify:
    cmd: >-
      rwp batch
      "ingest data/raw/pipeline/drop.csv data/raw/pipeline/step.csv --processed-root data/processed"
      --then
      "estimate tune data/processed/drop/drop.csv --out data/processed/estimator.json"
      "fit friction data/processed/drop/drop.csv --out data/processed/friction.json"
      "fit motor data/processed/step/step.csv --wheel 2 --out data/processed/motor.json"
    deps:
      - data/raw/pipeline/drop.csv
      - data/raw/pipeline/drop.meta.json
      - data/raw/pipeline/step.csv
      - data/raw/pipeline/step.meta.json
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/atomic_files.py
      - pipeline/batch.py
      - pipeline/cli.py
      - pipeline/control
      - pipeline/errors.py
      - pipeline/estimate
      - pipeline/identify
      - pipeline/model/__init__.py
      - pipeline/model/fit_overrides.py
      - pipeline/model/linear.py
      - pipeline/model/motor.py
      - pipeline/model/params.py
      - pipeline/model/plant.py
      - pipeline/model/sensor.py
      - pipeline/plotstyle.py
      - pipeline/precision.py
      - pipeline/recording.py
      - pipeline/rig/__init__.py
      - pipeline/rig/calibrate.py
      - pipeline/rig/calrecord.py
      - pipeline/rig/capture.py
      - pipeline/rig/check.py
      - pipeline/rig/foreign.py
      - pipeline/rig/ingest.py
      - pipeline/rig/link.py
      - pipeline/rig/locks.py
      - pipeline/rig/protocol.py
      - pipeline/rig/rawfile.py
      - pipeline/rig/readout.py
      - pipeline/sim/__init__.py
      - pipeline/sim/core.py
      - pipeline/sim/estimator_figure.py
      - pipeline/sim/estimator_merit.py
      - pipeline/sim/metrics.py
      - pipeline/sim/runner.py
      - pipeline/sim/synthetic.py
      - pipeline/stages/__init__.py
      - pipeline/stages/common.py
      - pipeline/stages/estimate.py
      - pipeline/stages/fit.py
      - pipeline/stages/operator.py
      - pipeline/stages/rig_command.py
      - pipeline/stages/rig_port.py
      - pipeline/vrig/__init__.py
      - pipeline/vrig/bench.py
      - pipeline/vrig/pty.py
      - pipeline/vrig/python_firmware.py
      - pipeline/vrig/serve.py
      - pipeline/vrig/simavr_firmware.py
      - pipeline/vrig/transport.py
      - pipeline/yamlio.py
    params:
      - sensor
      - motor
      - plant
      - sim.model
      - control.rate_hz
      - friction
      - identify.friction
      - identify.motor
      - identify.ra_measured
    outs:
      - data/processed/drop/drop.csv
      - data/processed/drop/drop.meta.json
      - data/processed/step/step.csv
      - data/processed/step/step.meta.json
      - data/processed/estimator.json:
          cache: false
      - data/processed/friction.json:
          cache: false
      - data/processed/motor.json:
          cache: false

  # ---- retuning on the identified model (pipeline/tune) -----------------------------------
  # The paper's gains kept, the estimator (and SMC boundary layer) tuned; this file also costs the
  # paper's gains as configured and with raw finite differences on the same validation draws.
  tune:
    matrix:
      law: [pd, smc, pid]
      mode: [paper]
    cmd: >-
      rwp tune --controller ${item.law} --mode ${item.mode}
      --friction data/processed/friction.json --motor data/processed/motor.json
      --overrides data/processed/estimator.json --out data/processed/tune/${item.law}_${item.mode}.yaml
    deps:
      - data/processed/friction.json
      - data/processed/motor.json
      - data/processed/estimator.json
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/atomic_files.py
      - pipeline/cli.py
      - pipeline/control
      - pipeline/errors.py
      - pipeline/estimate/__init__.py
      - pipeline/estimate/gains.py
      - pipeline/estimate/loop.py
      - pipeline/estimate/models.py
      - pipeline/model/__init__.py
      - pipeline/model/fit_overrides.py
      - pipeline/model/linear.py
      - pipeline/model/params.py
      - pipeline/model/plant.py
      - pipeline/model/sensor.py
      - pipeline/precision.py
      - pipeline/sim/__init__.py
      - pipeline/sim/core.py
      - pipeline/sim/metrics.py
      - pipeline/sim/runner.py
      - pipeline/stages/__init__.py
      - pipeline/stages/common.py
      - pipeline/stages/tune.py
      - pipeline/tune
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

  # Gains, estimator and boundary layer retuned: the answer does not depend on where the search
  # starts, so the paper's gains (control.<law>) are not read and a change of one does not rerun it.
  retune:
    matrix:
      law: [pd, smc, pid]
      mode: [tuned]
    cmd: >-
      rwp tune --controller ${item.law} --mode ${item.mode}
      --friction data/processed/friction.json --motor data/processed/motor.json
      --overrides data/processed/estimator.json --out data/processed/tune/${item.law}_${item.mode}.yaml
    deps:
      - data/processed/friction.json
      - data/processed/motor.json
      - data/processed/estimator.json
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/atomic_files.py
      - pipeline/cli.py
      - pipeline/control
      - pipeline/errors.py
      - pipeline/estimate/__init__.py
      - pipeline/estimate/gains.py
      - pipeline/estimate/loop.py
      - pipeline/estimate/models.py
      - pipeline/model/__init__.py
      - pipeline/model/fit_overrides.py
      - pipeline/model/linear.py
      - pipeline/model/params.py
      - pipeline/model/plant.py
      - pipeline/model/sensor.py
      - pipeline/precision.py
      - pipeline/sim/__init__.py
      - pipeline/sim/core.py
      - pipeline/sim/metrics.py
      - pipeline/sim/runner.py
      - pipeline/stages/__init__.py
      - pipeline/stages/common.py
      - pipeline/stages/tune.py
      - pipeline/tune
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
      - control.pid.feedforward   # the PID's keys the search does not tune
      - control.pid.integ_max
      - control.rest
      - sim
      - estimate
      - tune
    outs:
      - data/processed/tune/${item.law}_${item.mode}.yaml:
          cache: false

  # ---- simulation (pipeline/sim) on the identified model, `rwp batch`: the runs side by side, one
  # child process each ------------------------------------------------------------------------
  # Everything that follows from the fits and the tuned files without the rig, in one stage (one
  # start-up, nineteen commands over the cores, the longest first). Apart from the trials: a real
  # rig's trials are frozen, and its simulations must still follow a re-fit.
  # What the one stage costs: a change that reaches one run reruns them all. Most changes reach
  # all of them anyway (a re-fit, the estimator, control, sim, estimate: the paper's gains' runs
  # and the estimator's evaluation read the whole of control, sim and estimate); but a paper gain
  # (control.smc.eta) also reruns the tuned gains' runs, whose numbers it cannot change (their
  # gains come from the tuned files: the same bytes again), and a retune (new tuned files) also
  # reruns the paper's gains' runs and the estimator's evaluation, about 20 s of CPU more.
  # published: the gains as published, ideal sensing (sim/ideal: the numerical curves of Figs. 5-8),
  # the rig's sensing with raw finite differences (sim/published), and scored as the trials are
  # (sim_as_trial/published: hold + scatter, the ADC noise the drop fit found, the trials' own metric code).
  # paper: the paper's gains with the tuned estimator (the paper-mode tune), with the rig's sensing
  # (sim/paper) and scored as the trials (sim_as_trial/paper).
  # lqr: the identified plant exported (a python-control module, A B C D as JSON and .mat, the LQR
  # design; docs/model.md section 12) and the LQR law designed on it, simulated with ideal sensing
  # (lqr/sim/ideal), the rig's (lqr/sim/rig: ADC, the identified model-aided estimator) and scored as
  # the trials (lqr/sim_as_trial).
  # tuned: the tuned gains and estimator (the tuned files set each law's gains, control.estimator,
  # control.rest.enabled and estimate.bias_psd / edge_var_ratio, estimator.json the other noise
  # intensities), with the rest mode on (as tuned) and off (--set control.rest.enabled=false), with
  # the rig's sensing (sim/tuned, sim/norest) and scored as the trials (sim_as_trial/{tuned,norest}),
  # and on the previous fit's model (params.yaml report.previous_fit: the report's re-fit section
  # sets their indices beside sim/tuned's).
  # evaluate: the estimator's figures of merit and figure, the firmware's fixed gains, the fits'
  # figures, the model's evidence (for the report).
  sims:
    cmd: >-
      rwp batch
      "simulate --controller smc --controller pd --controller pid --as-trial 32 --friction
      data/processed/friction.json --motor data/processed/motor.json --overrides data/processed/estimator.json
      --overrides data/processed/tune/{law}_tuned.yaml --set control.rest.enabled=false --out-dir
      data/processed/sim_as_trial/norest"
      "estimate evaluate --overrides data/processed/estimator.json --out data/processed/estimate_eval.json"
      "simulate --controller smc --controller pd --controller pid --as-trial 32 --friction
      data/processed/friction.json --motor data/processed/motor.json --overrides data/processed/estimator.json
      --overrides data/processed/tune/{law}_tuned.yaml --out-dir data/processed/sim_as_trial/tuned"
      "simulate --controller lqr --as-trial 32 --friction data/processed/friction.json --motor
      data/processed/motor.json --overrides data/processed/estimator.json --set control.estimator=kalman_model
      --out-dir data/processed/lqr/sim_as_trial"
      "simulate --controller smc --controller pd --controller pid --as-trial 32 --friction
      data/processed/friction.json --motor data/processed/motor.json --overrides data/processed/estimator.json
      --overrides data/processed/tune/{law}_paper.yaml --out-dir data/processed/sim_as_trial/paper"
      "estimate figure --overrides data/processed/estimator.json --out-dir
      data/processed/report_inputs/estimate_figure"
      "fit figures --friction data/processed/friction.json --motor data/processed/motor.json --out-dir
      data/processed/report_inputs/fit_figures"
      "simulate --controller smc --controller pd --controller pid --sensing adc --friction
      data/processed/friction.json --motor data/processed/motor.json --overrides data/processed/estimator.json
      --overrides data/processed/tune/{law}_tuned.yaml --out-dir data/processed/sim/tuned"
      "simulate --controller smc --controller pd --controller pid --sensing adc --friction
      data/processed/friction.json --motor data/processed/motor.json --overrides data/processed/estimator.json
      --overrides data/processed/tune/{law}_tuned.yaml --set control.rest.enabled=false --out-dir
      data/processed/sim/norest"
      "simulate --controller smc --controller pd --controller pid --sensing adc --friction
      ${report.previous_fit.friction} --motor ${report.previous_fit.motor} --overrides
      data/processed/estimator.json --overrides data/processed/tune/{law}_tuned.yaml --out-dir
      data/processed/sim_previous_fit"
      "simulate --controller smc --controller pd --controller pid --sensing adc --friction
      data/processed/friction.json --motor data/processed/motor.json --overrides data/processed/estimator.json
      --overrides data/processed/tune/{law}_paper.yaml --out-dir data/processed/sim/paper"
      "simulate --controller smc --controller pd --controller pid --out-dir data/processed/sim/ideal
      --friction data/processed/friction.json --motor data/processed/motor.json"
      "simulate --controller smc --controller pd --controller pid --sensing adc --friction
      data/processed/friction.json --motor data/processed/motor.json --out-dir data/processed/sim/published"
      "simulate --controller lqr --sensing adc --friction data/processed/friction.json --motor
      data/processed/motor.json --overrides data/processed/estimator.json --set control.estimator=kalman_model
      --out-dir data/processed/lqr/sim/rig"
      "simulate --controller smc --controller pd --controller pid --as-trial 32 --friction
      data/processed/friction.json --motor data/processed/motor.json --out-dir
      data/processed/sim_as_trial/published"
      "simulate --controller lqr --friction data/processed/friction.json --motor data/processed/motor.json
      --out-dir data/processed/lqr/sim/ideal"
      "model evidence --out-dir data/processed/report_inputs/model"
      "export --friction data/processed/friction.json --motor data/processed/motor.json --out-dir
      data/processed/model"
      "estimate gains --overrides data/processed/estimator.json --set control.estimator=kalman_model --out
      data/processed/estimator_gains.json"
    deps:
      - data/processed/friction.json
      - data/processed/motor.json
      - data/processed/estimator.json
      - data/processed/tune/pd_paper.yaml
      - data/processed/tune/smc_paper.yaml
      - data/processed/tune/pid_paper.yaml
      - data/processed/drop/drop.meta.json
      - data/processed/step/step.meta.json
      - data/processed/tune/pd_tuned.yaml
      - data/processed/tune/smc_tuned.yaml
      - data/processed/tune/pid_tuned.yaml
      - ${report.previous_fit.friction}
      - ${report.previous_fit.motor}
      - data/processed/drop/drop.csv
      - data/processed/step/step.csv
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/atomic_files.py
      - pipeline/batch.py
      - pipeline/cli.py
      - pipeline/control
      - pipeline/errors.py
      - pipeline/estimate
      - pipeline/identify
      - pipeline/model/__init__.py
      - pipeline/model/evidence.py
      - pipeline/model/fit_overrides.py
      - pipeline/model/linear.py
      - pipeline/model/motor.py
      - pipeline/model/params.py
      - pipeline/model/plant.py
      - pipeline/model/sensor.py
      - pipeline/plotstyle.py
      - pipeline/precision.py
      - pipeline/recording.py
      - pipeline/sim/__init__.py
      - pipeline/sim/core.py
      - pipeline/sim/estimator_figure.py
      - pipeline/sim/estimator_merit.py
      - pipeline/sim/measured_trials.py
      - pipeline/sim/metrics.py
      - pipeline/sim/runner.py
      - pipeline/sim/synthetic.py
      - pipeline/stages/__init__.py
      - pipeline/stages/common.py
      - pipeline/stages/estimate.py
      - pipeline/stages/export.py
      - pipeline/stages/fit.py
      - pipeline/stages/fit_provenance.py
      - pipeline/stages/model.py
      - pipeline/stages/simulate.py
      - pipeline/tune/__init__.py
      - pipeline/tune/identified_model.py
      - pipeline/tune/robust.py
      - pipeline/tune/search.py
      - pipeline/tune/settle.py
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
      - virtual_rig
    outs:
      - data/processed/sim_as_trial/published:
          cache: false
      - data/processed/sim/published
      - data/processed/sim/ideal
      - data/processed/sim_as_trial/paper:
          cache: false
      - data/processed/sim/paper
      - data/processed/lqr/sim_as_trial:
          cache: false
      - data/processed/model:
          cache: false
      - data/processed/lqr/sim/rig
      - data/processed/lqr/sim/ideal
      - data/processed/sim_as_trial/tuned:
          cache: false
      - data/processed/sim_as_trial/norest:
          cache: false
      - data/processed/sim/tuned
      - data/processed/sim/norest
      - data/processed/sim_previous_fit
      - data/processed/estimate_eval.json:
          cache: false
      - data/processed/report_inputs/estimate_figure
      - data/processed/report_inputs/model
      - data/processed/report_inputs/fit_figures
      - data/processed/estimator_gains.json:
          cache: false

  # ---- trials through the rig protocol (virtual rig by default) ---------------------------
  # The paper's gains as published (raw finite differences) and with the tuned estimator (the
  # paper-mode tune: what the estimator alone buys on the rig), and the LQR (law code 3, the
  # identified estimator), and the tuned gains and estimator as a re-flashed rig would run them,
  # with the rest mode on and off (what the rest mode alone buys on the rig), through the rig
  # protocol: one stage, one start-up, thirteen sets over the cores. What that costs: a change that
  # reaches one law's trials reruns all thirteen sets (a paper gain reruns the tuned sets too, whose
  # gains come from the tuned files; a retune reruns the paper's gains' sets), about 2 s of CPU a set. `rwp
  # batch` runs the trials side by side on the virtual rig and one after another on a real one (one
  # port, one operator), so a real rig's trials are captured once and frozen (`dvc freeze trials`)
  trials:
    cmd: >-
      rwp batch
      "trial --controller lqr --label lqr --repeats 3 --no-progress --friction data/processed/friction.json
      --motor data/processed/motor.json --overrides data/processed/estimator.json --set
      control.estimator=kalman_model --raw-dir data/raw/pipeline/trial/lqr --processed-dir
      data/processed/lqr/trial --out data/processed/lqr/trial_lqr.json"
      "trial --controller pid --label paper --repeats 3 --no-progress --friction data/processed/friction.json
      --motor data/processed/motor.json --overrides data/processed/estimator.json --gains
      data/processed/tune/pid_paper.yaml --raw-dir data/raw/pipeline/trial/paper_pid --processed-dir
      data/processed/trial/paper_pid --out data/processed/trial/paper_pid.json"
      "trial --controller pid --label published --repeats 3 --no-progress --friction
      data/processed/friction.json --motor data/processed/motor.json --raw-dir
      data/raw/pipeline/trial/published_pid --processed-dir data/processed/trial/published_pid --out
      data/processed/trial/published_pid.json"
      "trial --controller pid --label tuned --repeats 3 --no-progress --friction data/processed/friction.json
      --motor data/processed/motor.json --overrides data/processed/estimator.json --gains
      data/processed/tune/pid_tuned.yaml --raw-dir data/raw/pipeline/trial/tuned_pid --processed-dir
      data/processed/trial/tuned_pid --out data/processed/trial/tuned_pid.json"
      "trial --controller pid --label norest --repeats 3 --no-progress --friction data/processed/friction.json
      --motor data/processed/motor.json --overrides data/processed/estimator.json --gains
      data/processed/tune/pid_tuned.yaml --raw-dir data/raw/pipeline/trial/norest_pid --processed-dir
      data/processed/trial/norest_pid --set control.rest.enabled=false --out
      data/processed/trial/norest_pid.json"
      "trial --controller pd --label tuned --repeats 3 --no-progress --friction data/processed/friction.json
      --motor data/processed/motor.json --overrides data/processed/estimator.json --gains
      data/processed/tune/pd_tuned.yaml --raw-dir data/raw/pipeline/trial/tuned_pd --processed-dir
      data/processed/trial/tuned_pd --out data/processed/trial/tuned_pd.json"
      "trial --controller pd --label paper --repeats 3 --no-progress --friction data/processed/friction.json
      --motor data/processed/motor.json --overrides data/processed/estimator.json --gains
      data/processed/tune/pd_paper.yaml --raw-dir data/raw/pipeline/trial/paper_pd --processed-dir
      data/processed/trial/paper_pd --out data/processed/trial/paper_pd.json"
      "trial --controller pd --label published --repeats 3 --no-progress --friction
      data/processed/friction.json --motor data/processed/motor.json --raw-dir
      data/raw/pipeline/trial/published_pd --processed-dir data/processed/trial/published_pd --out
      data/processed/trial/published_pd.json"
      "trial --controller pd --label norest --repeats 3 --no-progress --friction data/processed/friction.json
      --motor data/processed/motor.json --overrides data/processed/estimator.json --gains
      data/processed/tune/pd_tuned.yaml --raw-dir data/raw/pipeline/trial/norest_pd --processed-dir
      data/processed/trial/norest_pd --set control.rest.enabled=false --out
      data/processed/trial/norest_pd.json"
      "trial --controller smc --label tuned --repeats 3 --no-progress --friction data/processed/friction.json
      --motor data/processed/motor.json --overrides data/processed/estimator.json --gains
      data/processed/tune/smc_tuned.yaml --raw-dir data/raw/pipeline/trial/tuned_smc --processed-dir
      data/processed/trial/tuned_smc --out data/processed/trial/tuned_smc.json"
      "trial --controller smc --label norest --repeats 3 --no-progress --friction data/processed/friction.json
      --motor data/processed/motor.json --overrides data/processed/estimator.json --gains
      data/processed/tune/smc_tuned.yaml --raw-dir data/raw/pipeline/trial/norest_smc --processed-dir
      data/processed/trial/norest_smc --set control.rest.enabled=false --out
      data/processed/trial/norest_smc.json"
      "trial --controller smc --label paper --repeats 3 --no-progress --friction data/processed/friction.json
      --motor data/processed/motor.json --overrides data/processed/estimator.json --gains
      data/processed/tune/smc_paper.yaml --raw-dir data/raw/pipeline/trial/paper_smc --processed-dir
      data/processed/trial/paper_smc --out data/processed/trial/paper_smc.json"
      "trial --controller smc --label published --repeats 3 --no-progress --friction
      data/processed/friction.json --motor data/processed/motor.json --raw-dir
      data/raw/pipeline/trial/published_smc --processed-dir data/processed/trial/published_smc --out
      data/processed/trial/published_smc.json"
    deps:
      - data/processed/friction.json
      - data/processed/motor.json
      - data/processed/estimator.json
      - data/processed/tune/smc_paper.yaml
      - data/processed/tune/pd_paper.yaml
      - data/processed/tune/pid_paper.yaml
      - data/processed/tune/smc_tuned.yaml
      - data/processed/tune/pd_tuned.yaml
      - data/processed/tune/pid_tuned.yaml
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/atomic_files.py
      - pipeline/batch.py
      - pipeline/cli.py
      - pipeline/control
      - pipeline/errors.py
      - pipeline/estimate/__init__.py
      - pipeline/estimate/gains.py
      - pipeline/estimate/loop.py
      - pipeline/estimate/models.py
      - pipeline/model/__init__.py
      - pipeline/model/fit_overrides.py
      - pipeline/model/linear.py
      - pipeline/model/params.py
      - pipeline/model/plant.py
      - pipeline/model/sensor.py
      - pipeline/precision.py
      - pipeline/recording.py
      - pipeline/rig/__init__.py
      - pipeline/rig/calrecord.py
      - pipeline/rig/capture.py
      - pipeline/rig/ingest.py
      - pipeline/rig/link.py
      - pipeline/rig/liveplot.py
      - pipeline/rig/locks.py
      - pipeline/rig/protocol.py
      - pipeline/rig/rawfile.py
      - pipeline/rig/readout.py
      - pipeline/rig/trial_metrics.py
      - pipeline/rig/trial_summary.py
      - pipeline/sim/__init__.py
      - pipeline/sim/metrics.py
      - pipeline/stages/__init__.py
      - pipeline/stages/common.py
      - pipeline/stages/rig_port.py
      - pipeline/stages/trial.py
      - pipeline/tune/__init__.py
      - pipeline/tune/tuned_file.py
      - pipeline/vrig/__init__.py
      - pipeline/vrig/bench.py
      - pipeline/vrig/pty.py
      - pipeline/vrig/python_firmware.py
      - pipeline/vrig/serve.py
      - pipeline/vrig/simavr_firmware.py
      - pipeline/vrig/transport.py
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
      - control.smc
      - control.rest
      - sim.dt
      - sim.settle_band_deg
      - sim.recovery_s
      - control.pd
      - control.pid
      - control.lqr
      - estimate
    outs:
      - data/raw/pipeline/trial/published_smc
      - data/processed/trial/published_smc
      - data/processed/trial/published_smc.json:
          cache: false
      - data/raw/pipeline/trial/published_pd
      - data/processed/trial/published_pd
      - data/processed/trial/published_pd.json:
          cache: false
      - data/raw/pipeline/trial/published_pid
      - data/processed/trial/published_pid
      - data/processed/trial/published_pid.json:
          cache: false
      - data/raw/pipeline/trial/paper_smc
      - data/processed/trial/paper_smc
      - data/processed/trial/paper_smc.json:
          cache: false
      - data/raw/pipeline/trial/paper_pd
      - data/processed/trial/paper_pd
      - data/processed/trial/paper_pd.json:
          cache: false
      - data/raw/pipeline/trial/paper_pid
      - data/processed/trial/paper_pid
      - data/processed/trial/paper_pid.json:
          cache: false
      - data/raw/pipeline/trial/lqr
      - data/processed/lqr/trial
      - data/processed/lqr/trial_lqr.json:
          cache: false
      - data/raw/pipeline/trial/tuned_smc
      - data/processed/trial/tuned_smc
      - data/processed/trial/tuned_smc.json:
          cache: false
      - data/raw/pipeline/trial/tuned_pd
      - data/processed/trial/tuned_pd
      - data/processed/trial/tuned_pd.json:
          cache: false
      - data/raw/pipeline/trial/tuned_pid
      - data/processed/trial/tuned_pid
      - data/processed/trial/tuned_pid.json:
          cache: false
      - data/raw/pipeline/trial/norest_smc
      - data/processed/trial/norest_smc
      - data/processed/trial/norest_smc.json:
          cache: false
      - data/raw/pipeline/trial/norest_pd
      - data/processed/trial/norest_pd
      - data/processed/trial/norest_pd.json:
          cache: false
      - data/raw/pipeline/trial/norest_pid
      - data/processed/trial/norest_pid
      - data/processed/trial/norest_pid.json:
          cache: false

  # ---- the compiled firmware on a simulated ATmega328P (simavr; firmware/install-deps.sh) --
  # Measured where avr-gcc and simavr are on PATH; elsewhere the committed measurement (git-tracked,
  # persisted) is kept, marked as an older build's when the firmware's sources changed since.
  firmware_timing:
    cmd: python benchmarks/firmware_timing.py --out data/processed/firmware_timing.json
    deps:
      - firmware/rwp
      - firmware/simavr
      - firmware/Makefile
      - benchmarks/bench_firmware.py
      - benchmarks/firmware_timing.py
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/atomic_files.py
      - pipeline/control
      - pipeline/errors.py
      - pipeline/estimate/__init__.py
      - pipeline/estimate/gains.py
      - pipeline/estimate/loop.py
      - pipeline/estimate/models.py
      - pipeline/model/__init__.py
      - pipeline/model/linear.py
      - pipeline/model/params.py
      - pipeline/model/plant.py
      - pipeline/model/sensor.py
      - pipeline/precision.py
      - pipeline/rig/__init__.py
      - pipeline/rig/calrecord.py
      - pipeline/rig/capture.py
      - pipeline/rig/firmware_header.py
      - pipeline/rig/link.py
      - pipeline/rig/locks.py
      - pipeline/rig/protocol.py
      - pipeline/rig/rawfile.py
      - pipeline/vrig/__init__.py
      - pipeline/vrig/bench.py
      - pipeline/vrig/pty.py
      - pipeline/vrig/python_firmware.py
      - pipeline/vrig/scripted_host.py
      - pipeline/vrig/simavr_firmware.py
      - pipeline/vrig/transport.py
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

  # ---- the report (pipeline/report): reads files only -------------------------------------
  # first the smoothed rates of the trials it draws (Figs. 7-8; one start-up for both: the smoothing
  # is small, and what reruns it reaches the report anyway but report.previous_fit)
  report:
    cmd: >-
      rwp batch
      "estimate smooth data/processed/trial/published_smc.json data/processed/trial/tuned_smc.json
      --overrides data/processed/estimator.json --out-dir data/processed/report_inputs/smoothed"
      --then
      "report --sim-root data/processed/sim --trial-dir data/processed/trial --tune-dir data/processed/tune
      --as-trial-dir data/processed/sim_as_trial --friction data/processed/friction.json --motor
      data/processed/motor.json --estimate-eval data/processed/estimate_eval.json --overrides
      data/processed/estimator.json --raw-meta data/raw/pipeline/drop.meta.json --raw-meta
      data/raw/pipeline/step.meta.json --firmware-timing data/processed/firmware_timing.json --out reports
      --previous-sim-dir data/processed/sim_previous_fit --model-evidence
      data/processed/report_inputs/model --smoothed data/processed/report_inputs/smoothed --estimate-figure
      data/processed/report_inputs/estimate_figure --fit-figures data/processed/report_inputs/fit_figures
      --lqr-dir data/processed/lqr --model-dir data/processed/model"
    deps:
      - data/processed/sim/ideal
      - data/processed/sim/published
      - data/processed/sim/paper
      - data/processed/sim/tuned
      - data/processed/sim/norest
      - data/processed/sim_as_trial/published
      - data/processed/sim_as_trial/paper
      - data/processed/sim_as_trial/norest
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
      - data/processed/trial/norest_smc.json
      - data/processed/trial/norest_pd.json
      - data/processed/trial/norest_pid.json
      - data/processed/trial/norest_smc
      - data/processed/trial/norest_pd
      - data/processed/trial/norest_pid
      - data/processed/trial/paper_smc.json
      - data/processed/trial/paper_pd.json
      - data/processed/trial/paper_pid.json
      - data/processed/trial/paper_smc
      - data/processed/trial/paper_pd
      - data/processed/trial/paper_pid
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
      - data/processed/report_inputs/estimate_figure
      - data/processed/report_inputs/fit_figures
      - data/processed/model/lqr.json         # the LQR section (ours): its design and its runs
      - data/processed/lqr/sim/ideal
      - data/processed/lqr/sim/rig
      - data/processed/lqr/sim_as_trial
      - data/processed/lqr/trial_lqr.json
      - pipeline/__init__.py
      - pipeline/_jitcache.py
      - pipeline/atomic_files.py
      - pipeline/batch.py
      - pipeline/cli.py
      - pipeline/control
      - pipeline/errors.py
      - pipeline/estimate
      - pipeline/model/__init__.py
      - pipeline/model/fit_overrides.py
      - pipeline/model/linear.py
      - pipeline/model/params.py
      - pipeline/model/plant.py
      - pipeline/model/sensor.py
      - pipeline/plotstyle.py
      - pipeline/precision.py
      - pipeline/recording.py
      - pipeline/report
      - pipeline/sim/__init__.py
      - pipeline/sim/core.py
      - pipeline/sim/estimator_figure.py
      - pipeline/sim/estimator_merit.py
      - pipeline/sim/metrics.py
      - pipeline/sim/runner.py
      - pipeline/stages/__init__.py
      - pipeline/stages/common.py
      - pipeline/stages/estimate.py
      - pipeline/yamlio.py
    params:
      - report           # report.previous_fit
      - sensor           # the smoothed rates
      - estimate
    # git-tracked, so the repository shows the report. persist: DVC would otherwise delete these
    # before `rwp report` runs, and an interrupted repro would leave no report; rwp report writes
    # them as one set (all new, or all as they were, pipeline.atomic_files.output_set)
    outs:
      - data/processed/report_inputs/smoothed     # rwp estimate smooth's, before the report
      - reports/tables:
          cache: false
          persist: true
      - reports/report.md:
          cache: false
          persist: true
      - reports/report.html:
          cache: false
          persist: true
      - reports/report.pdf:
          cache: false
          persist: true
      - reports/metrics.json:      # every number the tables show (some six hundred)
          cache: false
          persist: true
      - reports/figures_pdf:       # the figures as PDF, for LaTeX (not plots: DVC renders images only)
          cache: false
          persist: true
    metrics:
      - reports/headline.json:     # 38 numbers: dvc metrics show, dvc exp show
          cache: false
          persist: true
    plots:
      - reports/figures:           # PNG only
          cache: false
          persist: true

# Traces as DVC plots: `dvc plots show` draws them, `dvc plots diff REV` (or an experiment's name)
# overlays two runs' angle against time.
plots:
  - angle_simulation_ideal:
      title: "Simulation, the paper's gains, ideal sensing: angle [rad] against time [s]"
      x: t_s
      y:
        data/processed/sim/ideal/smc.csv: theta_rad
        data/processed/sim/ideal/pd.csv: theta_rad
        data/processed/sim/ideal/pid.csv: theta_rad
  - angle_simulation_tuned:
      title: "Simulation, the tuned gains and estimator, the rig's sensing: angle [rad] against time [s]"
      x: t_s
      y:
        data/processed/sim/tuned/smc.csv: theta_rad
        data/processed/sim/tuned/pd.csv: theta_rad
        data/processed/sim/tuned/pid.csv: theta_rad
  - angle_trial_published:
      title: "Trials (first repeat), the paper's gains: measured angle [rad] against time [s]"
      x: t_s
      y:
        data/processed/trial/published_smc/published/published_smc_r1.csv: theta_rad
        data/processed/trial/published_pd/published/published_pd_r1.csv: theta_rad
        data/processed/trial/published_pid/published/published_pid_r1.csv: theta_rad
  - angle_trial_tuned:
      title: "Trials (first repeat), the tuned gains and estimator: measured angle [rad] against time [s]"
      x: t_s
      y:
        data/processed/trial/tuned_smc/tuned/tuned_smc_r1.csv: theta_rad
        data/processed/trial/tuned_pd/tuned/tuned_pd_r1.csv: theta_rad
        data/processed/trial/tuned_pid/tuned/tuned_pid_r1.csv: theta_rad
