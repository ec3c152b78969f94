# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: smc
mode: paper
values:
  control.smc.delta: 0.14454398
  estimate.bias_psd: 0.015135612
  estimate.edge_var_ratio: 2.7542287
overrides:
  control.smc.delta: 0.14454398
  estimate.bias_psd: 0.015135612
  estimate.edge_var_ratio: 2.7542287
  control.estimator: kalman_model
  control.rest.enabled: false
cost:
  tuned:
    itae_mean: 16.662607
    itae_tail: 34.405727
    rms_v_mean: 1.1899225
    fell_fraction: 0.0
    chatter: 0.0
    rms_v_after_recovery: 0.75645719
    relay_switches_per_s: 20.360156
    upright_code_frac: 0.96787969
    iae_2s_mean: 3.5106449
    robust_itae: 51.068334
    cost: 139.78728
    itae_worst: 46.808721
    iae_mean: 5.9835248
    standard_error: 1.155879
  paper_gains_as_configured:
    itae_mean: 19.85425
    itae_tail: 31.154544
    rms_v_mean: 5.8463586
    fell_fraction: 0.0
    chatter: 0.17055156
    rms_v_after_recovery: 5.5487078
    relay_switches_per_s: 19.21875
    upright_code_frac: 0.82889687
    iae_2s_mean: 3.3014346
    robust_itae: 51.008794
    cost: 356.6922
    itae_worst: 41.039693
    iae_mean: 6.3323257
  paper_gains_raw_fd:
    itae_mean: 18.350483
    itae_tail: 37.619844
    rms_v_mean: 5.1568192
    fell_fraction: 0.0
    chatter: 0.13963281
    rms_v_after_recovery: 2.0881519
    relay_switches_per_s: 40.601562
    upright_code_frac: 0.97506875
    iae_2s_mean: 3.7586987
    robust_itae: 55.970326
    cost: 312.97372
    itae_worst: 47.462977
    iae_mean: 6.4766312
equally_good:
  control.smc.delta:
  - 0.033113112
  - 0.16595869
  estimate.bias_psd:
  - 0.015135612
  - 0.023988329
  estimate.edge_var_ratio:
  - 2.2908677
  - 3.0199517
standard_error: 1.1670958
best_cost: 138.91919
rule: 'the gentlest equally good answer: from a local minimum of the validation cost
  on a fixed log10 grid of 0.02 decades, each value moved in turn toward a lower loop
  bandwidth (smaller gains, process noise and cut-off; larger boundary layer and measurement
  variance) while the cost stays within one Monte Carlo standard error of that minimum'
at_search_bound: []
region_of_attraction:
  roa_deg: 33.25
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
    best_cost: 137.02251
    shortlist: 6
  check:
    seed: 1
    draws: 16
    generations: 4
    evaluations: 5
    best_on_its_draws: 132.92851
    validated: 2
    best_validated:
      control.smc.delta: 0.20892961
      estimate.bias_psd: 0.017378008
      estimate.edge_var_ratio: 1.1481536
    validation_cost: 139.67932
    minus_settled_best: 0.7601252
    standard_error: 2.404025
    resolvably_better: false
  budget: 8
  popsize: 4
  settle:
    validated: 62
    equally_good_validated: 18
    grid_decades: 0.02
    best_values:
      control.smc.delta: 0.13803843
      estimate.bias_psd: 0.019952623
      estimate.edge_var_ratio: 2.7542287
    lowest_cost_validated: 138.30582
  seconds: 14.93
  cpu_s:
    global: 5.08
    settle: 20.14
    check: 2.1
    baselines: 0.71
    region_of_attraction: 0.7
  simulations:
    global: 3456
    settle: 16384
    check: 960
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
