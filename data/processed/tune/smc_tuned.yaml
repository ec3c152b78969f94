# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: smc
mode: tuned
values:
  control.smc.eta: 15.848932
  control.smc.gamma: 13.803843
  control.smc.delta: 0.63095734
  estimate.bias_psd: 0.013803843
  estimate.edge_var_ratio: 1.5848932
overrides:
  control.smc.eta: 15.848932
  control.smc.gamma: 13.803843
  control.smc.delta: 0.63095734
  estimate.bias_psd: 0.013803843
  estimate.edge_var_ratio: 1.5848932
  control.estimator: kalman_model
  control.rest.enabled: true
cost:
  tuned:
    itae_mean: 14.295018
    itae_tail: 30.970301
    rms_v_mean: 1.4554635
    fell_fraction: 0.0
    chatter: 2.34375e-06
    rms_v_after_recovery: 0.068817231
    relay_switches_per_s: 0.12890625
    upright_code_frac: 0.97667656
    iae_2s_mean: 1.6045392
    robust_itae: 45.265319
    cost: 78.723086
    itae_worst: 40.146173
    iae_mean: 3.8749854
    standard_error: 1.2053298
equally_good:
  control.smc.eta:
  - 15.848932
  - 16.595869
  control.smc.gamma:
  - 13.803843
  - 21.877616
  control.smc.delta:
  - 0.39810717
  - 0.83176377
  estimate.bias_psd:
  - 0.01
  - 0.020892961
  estimate.edge_var_ratio:
  - 1.1481536
  - 1.7378008
standard_error: 1.8110105
best_cost: 77.421791
rule: 'the gentlest equally good answer: from a local minimum of the validation cost
  on a fixed log10 grid of 0.02 decades, each value moved in turn toward a lower loop
  bandwidth (smaller gains, process noise and cut-off; larger boundary layer and measurement
  variance) while the cost stays within one Monte Carlo standard error of that minimum'
at_search_bound: []
region_of_attraction:
  roa_deg: 40.25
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
    best_cost: 70.446625
    shortlist: 6
  check:
    seed: 1
    draws: 16
    generations: 4
    evaluations: 5
    best_on_its_draws: 78.66618
    validated: 2
    best_validated:
      control.smc.eta: 12.022644
      control.smc.gamma: 10.0
      control.smc.delta: 0.63095734
      estimate.bias_psd: 0.036307805
      estimate.edge_var_ratio: 0.057543994
    validation_cost: 86.215184
    minus_settled_best: 8.7933928
    standard_error: 2.0377221
    resolvably_better: false
  budget: 8
  popsize: 4
  settle:
    validated: 105
    equally_good_validated: 31
    grid_decades: 0.02
    best_values:
      control.smc.eta: 15.848932
      control.smc.gamma: 21.877616
      control.smc.delta: 0.57543994
      estimate.bias_psd: 0.014454398
      estimate.edge_var_ratio: 1.2022644
    lowest_cost_validated: 77.421791
  seconds: 23.02
  cpu_s:
    global: 9.79
    settle: 29.81
    check: 2.52
    baselines: 0.27
    region_of_attraction: 0.34
  simulations:
    global: 5760
    settle: 27392
    check: 1600
    baselines: 256
    region_of_attraction: 480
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
