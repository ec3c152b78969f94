# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: pid
mode: paper
values:
  estimate.bias_psd: 0.13182567
  estimate.edge_var_ratio: 3.1622777
overrides:
  estimate.bias_psd: 0.13182567
  estimate.edge_var_ratio: 3.1622777
  control.estimator: kalman_model
  control.rest.enabled: false
cost:
  tuned:
    itae_mean: 15.303118
    itae_tail: 31.251801
    rms_v_mean: 2.1332321
    fell_fraction: 0.0
    chatter: 0.0057257813
    rms_v_after_recovery: 0.98707933
    relay_switches_per_s: 10.349219
    upright_code_frac: 0.97377187
    iae_2s_mean: 1.514048
    robust_itae: 46.554919
    cost: 98.344948
    itae_worst: 40.24772
    iae_mean: 3.9508952
    standard_error: 1.0561522
  paper_gains_as_configured:
    itae_mean: 21.873577
    itae_tail: 29.380411
    rms_v_mean: 8.2251208
    fell_fraction: 0.0
    chatter: 0.39841328
    rms_v_after_recovery: 8.1425191
    relay_switches_per_s: 22.475
    upright_code_frac: 0.68467969
    iae_2s_mean: 1.6957934
    robust_itae: 51.253988
    cost: 583.37475
    itae_worst: 36.567427
    iae_mean: 5.1845485
  paper_gains_raw_fd:
    itae_mean: 18.52319
    itae_tail: 38.030682
    rms_v_mean: 6.065694
    fell_fraction: 0.0
    chatter: 0.24168594
    rms_v_after_recovery: 2.5072036
    relay_switches_per_s: 58.652344
    upright_code_frac: 0.967725
    iae_2s_mean: 3.8665427
    robust_itae: 56.553873
    cost: 431.22094
    itae_worst: 46.173497
    iae_mean: 6.6309569
equally_good:
  estimate.bias_psd:
  - 0.083176377
  - 0.27542287
  estimate.edge_var_ratio:
  - 1.8197009
  - 3.1622777
standard_error: 1.3700508
best_cost: 97.520984
rule: 'the gentlest equally good answer: from a local minimum of the validation cost
  on a fixed log10 grid of 0.02 decades, each value moved in turn toward a lower loop
  bandwidth (smaller gains, process noise and cut-off; larger boundary layer and measurement
  variance) while the cost stays within one Monte Carlo standard error of that minimum'
at_search_bound:
- estimate.edge_var_ratio
region_of_attraction:
  roa_deg: 32.75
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
    best_cost: 98.267425
    shortlist: 6
  check:
    seed: 1
    draws: 16
    generations: 4
    evaluations: 5
    best_on_its_draws: 94.697163
    validated: 2
    best_validated:
      estimate.bias_psd: 0.087096359
      estimate.edge_var_ratio: 1.8197009
    validation_cost: 98.117354
    minus_settled_best: 0.59636952
    standard_error: 1.4439088
    resolvably_better: false
  budget: 8
  popsize: 4
  settle:
    validated: 33
    equally_good_validated: 17
    grid_decades: 0.02
    best_values:
      estimate.bias_psd: 0.15135612
      estimate.edge_var_ratio: 2.8840315
    lowest_cost_validated: 97.520984
  seconds: 8.71
  cpu_s:
    global: 3.77
    settle: 10.03
    check: 1.47
    baselines: 0.69
    region_of_attraction: 0.67
  simulations:
    global: 2304
    settle: 8960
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
