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
    cmd: rwp report --sim-dir data/processed/sim --out reports --firmware-timing data/processed/firmware_timing.json
    deps:
      - data/processed/sim
      - data/processed/firmware_timing.json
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
