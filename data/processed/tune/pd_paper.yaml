# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: pd
mode: paper
values:
  estimate.bias_psd: 0.034673685
  estimate.edge_var_ratio: 3.0199517
overrides:
  estimate.bias_psd: 0.034673685
  estimate.edge_var_ratio: 3.0199517
  control.estimator: kalman_model
  control.rest.enabled: false
cost:
  tuned:
    itae_mean: 22.19143
    itae_tail: 42.455149
    rms_v_mean: 1.820267
    fell_fraction: 0.0
    chatter: 0.0
    rms_v_after_recovery: 1.6666911
    relay_switches_per_s: 21.898438
    upright_code_frac: 0.96523594
    iae_2s_mean: 5.6458219
    robust_itae: 64.646579
    cost: 206.05646
    itae_worst: 53.45901
    iae_mean: 9.1214037
    standard_error: 1.1396426
  paper_gains_as_configured:
    itae_mean: 21.593756
    itae_tail: 35.736276
    rms_v_mean: 5.6368354
    fell_fraction: 0.0
    chatter: 0.19425391
    rms_v_after_recovery: 5.124775
    relay_switches_per_s: 32.408594
    upright_code_frac: 0.86478125
    iae_2s_mean: 5.2633905
    robust_itae: 57.330032
    cost: 427.57185
    itae_worst: 43.493617
    iae_mean: 8.4604389
  paper_gains_raw_fd:
    itae_mean: 17.75938
    itae_tail: 36.675885
    rms_v_mean: 5.7675475
    fell_fraction: 0.0
    chatter: 0.21583594
    rms_v_after_recovery: 1.9222585
    relay_switches_per_s: 35.20625
    upright_code_frac: 0.97772813
    iae_2s_mean: 3.7708099
    robust_itae: 54.435265
    cost: 383.5353
    itae_worst: 48.040165
    iae_mean: 6.4044232
equally_good:
  estimate.bias_psd:
  - 0.027542287
  - 0.052480746
  estimate.edge_var_ratio:
  - 2.3988329
  - 3.1622777
standard_error: 1.0811367
best_cost: 206.30305
rule: 'the gentlest equally good answer: from a local minimum of the validation cost
  on a fixed log10 grid of 0.02 decades, each value moved in turn toward a lower loop
  bandwidth (smaller gains, process noise and cut-off; larger boundary layer and measurement
  variance) while the cost stays within one Monte Carlo standard error of that minimum'
at_search_bound: []
region_of_attraction:
  roa_deg: 39.75
  grid_step_deg: 0.25
  searched_to_deg: 60.0
  starts: 480
  physical_bound_deg: 43.144248
search:
  global:
    seed: 7919
    draws: the validation draws' first 1 replicates
    generations: 8
    evaluations: 9
    best_cost: 203.86354
    shortlist: 6
  check:
    seed: 1
    draws: 16
    generations: 4
    evaluations: 5
    best_on_its_draws: 198.56809
    validated: 2
    best_validated:
      estimate.bias_psd: 0.036307805
      estimate.edge_var_ratio: 3.0199517
    validation_cost: 205.79405
    minus_settled_best: -0.50900025
    standard_error: 0.52728113
    resolvably_better: false
  budget: 8
  popsize: 4
  settle:
    validated: 35
    equally_good_validated: 18
    grid_decades: 0.02
    best_values:
      estimate.bias_psd: 0.045708819
      estimate.edge_var_ratio: 2.8840315
    lowest_cost_validated: 205.19057
  seconds: 13.75
  cpu_s:
    global: 6.6
    settle: 11.54
    check: 1.52
    baselines: 0.69
    region_of_attraction: 0.75
  simulations:
    global: 2304
    settle: 9472
    check: 640
    baselines: 512
    region_of_attraction: 736
draws:
  validation:
    n: 256
    seed: 7919
    replicates: 8
    sampling: scrambled Sobol' (|theta0|, sign, grid offset, noise level, plant)
    uncertainty:
      Cv: 1.21e-05
      Cc: 1.951e-05
      inertia_rel: 8.539998e-05
      torque_rel: 0.00034866344
      source: identification
      corr_cv_cc: 0.0
    theta0_range_deg:
    - 2.0
    - 10.0
    noise_counts_range:
    - 0.0
    - 0.3
  check:
    n: 16
    seed: 1
    replicates: 1
    sampling: scrambled Sobol' (|theta0|, sign, grid offset, noise level, plant)
    uncertainty:
      Cv: 1.21e-05
      Cc: 1.951e-05
      inertia_rel: 8.539998e-05
      torque_rel: 0.00034866344
      source: identification
      corr_cv_cc: 0.0
    theta0_range_deg:
    - 2.0
    - 10.0
    noise_counts_range:
    - 0.0
    - 0.3
weights:
  itae_mean: 1.0
  itae_tail: 1.0
  rms_v: 0.1
  fall: 1000.0
  fall_itae: 500.0
  chatter: 1000.0
  sat_tol: 0.02
  rms_v_after_recovery: 10.0
  relay_switches_per_s: 0.5
  upright_miss: 20.0
  iae_2s: 20.0
provenance:
  source: simulation (virtual rig model)
  model: lagrange
  sensing: adc
  estimator: kalman_model
  allocation: equal_torque
  rate_hz: 500.0
  identified:
    friction:
      Cv: 0.00431948
      Cv_stderr: 1.21e-05
      Cc: 0.00853544
      Cc_stderr: 1.951e-05
      I: 0.024789233
      I_stderr: 2.117e-06
      wheels: free
      sources:
      - file: data/processed/drop/drop.csv
        sha256: b3f40b618f2fff4cabc097975e764e3053cb4e62d53f8d1076351e8e3d7055f7
      model: vc
      Cq: 0.0
      Cq_stderr: null
      verdict: good
    motor:
      K: 55.311279
      tau: 6.046459
      Kt: 0.0062962395
      Ra: 1.0589008
      b: 7.006341e-05
      Ra_stderr: 0.0003692
      sources:
      - file: data/processed/step/step.csv
        sha256: d9f3bb9d5c66f3e22fd35f05af27a9d09cc9884992e5b6c01fd1eaee1d5c12c8
  params_file: params.yaml
  parameters:
    libraries:
      numpy: 2.4.6
      scipy: 1.17.1
      numba: 0.68.1
    precedence: package defaults < params file < identified (--friction, --motor)
      < override files (--overrides, --gains) < command-line options < --set
    applied:
    - source: params file
      file: params.yaml
    - source: identified
      files:
        friction: data/processed/friction.json
        motor: data/processed/motor.json
      keys:
      - friction.Cc
      - friction.Cq
      - friction.Cv
      - motor.Kt
      - motor.Kv
      - motor.Ra
      - motor.b
      - plant.I_arm_fit
    - source: override file
      file: data/processed/estimator.json
      keys:
      - estimate.accel_psd
      - estimate.bias_psd
      - estimate.jerk_psd
    - source: command-line options
      keys:
      - control.estimator
      - control.rest.enabled
      - sim.sensing
    set: {}
  design_model:
    plant:
      m1: 0.21
      r1: 0.11
      m2: 0.13
      r2: 0.1
      mp: 0.16
      l: 0.5
      g: 9.81
      I_arm_fit: 0.024789233
    friction:
      Cv: 0.00431948
      Cc: 0.00853544
      Cq: 0.0
    motor:
      Ra: 1.0589008
      Kt: 0.0062962395
      Kv: 0.0062962395
      b: 7.006341e-05
      v_max: 12.0
      pwm_max: 255
      pwm_quantise: true
      no_load_rpm: 18200.0
      v_rated: 12.0
      K: 54.62
      tau: 5.88
