# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: pid
mode: paper
values:
  estimate.bias_psd: 0.012988449140557507
  estimate.edge_var_ratio: 3.015909211401915
overrides:
  estimate.bias_psd: 0.012988449140557507
  estimate.edge_var_ratio: 3.015909211401915
  control.estimator: kalman_model
  control.rest.enabled: false
cost:
  tuned:
    itae_mean: 15.060923912988851
    itae_worst: 31.84317605579775
    rms_v_mean: 2.0352951455151453
    fell_fraction: 0.0
    chatter: 0.0048718749999999995
    iae_mean: 3.8918862753114007
    rms_v_after_recovery: 0.8609581039269625
    relay_switches_per_s: 9.659374999999999
    upright_code_frac: 0.9786
    iae_2s_mean: 1.4937735644452632
    robust_itae: 46.904099968786596
    cost: 95.722244311513
  paper_gains_as_configured:
    itae_mean: 21.78975994783086
    itae_worst: 29.32415537014285
    rms_v_mean: 8.550141849269467
    fell_fraction: 0.0
    chatter: 0.418303125
    iae_mean: 5.140793046158597
    rms_v_after_recovery: 8.509535893090607
    relay_switches_per_s: 24.65
    upright_code_frac: 0.66905625
    iae_2s_mean: 1.667032763979999
    robust_itae: 51.11391531797371
    cost: 607.6519437134068
  paper_gains_raw_fd:
    itae_mean: 17.890278590680047
    itae_worst: 44.72952287880354
    rms_v_mean: 6.03816466332408
    fell_fraction: 0.0
    chatter: 0.23743124999999998
    iae_mean: 6.413775670930455
    rms_v_after_recovery: 2.459476386592918
    relay_switches_per_s: 57.3125
    upright_code_frac: 0.9686125
    iae_2s_mean: 3.7506307557875624
    robust_itae: 62.61980146948359
    cost: 429.5462469174964
improvement_robust_itae: 0.08236143373088012
improvement_itae_mean: 0.30880725859083424
region_of_attraction:
  roa_deg: 36.25
  grid_step_deg: 0.25
  searched_to_deg: 60.0
  physical_bound_deg: 43.14435876977039
search:
  generations: 15
  evaluations: 192
  seconds: 13.42
  budget: 15
  popsize: 6
  seed: 1
draws:
  n: 64
  seed: 1
  uncertainty:
    Cv: 1.2050952794312696e-05
    Cc: 1.932594556224016e-05
    inertia_rel: 8.584319824905729e-05
    torque_rel: 0.00034865365478853284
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
  itae_worst: 1.0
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
      Cv: 0.00431963884158625
      Cv_stderr: 1.2050952794312696e-05
      Cc: 0.008535158734807494
      Cc_stderr: 1.932594556224016e-05
      I: 0.02478924618600534
      I_stderr: 2.1279881747899436e-06
      wheels: free
      sources:
      - file: data/processed/drop/drop.csv
        sha256: b3f40b618f2fff4cabc097975e764e3053cb4e62d53f8d1076351e8e3d7055f7
      model: vc
      Cq: 0.0
      Cq_stderr: null
      verdict: good
    motor:
      K: 55.31127778202557
      tau: 6.046458773289318
      Kt: 0.0062962395069321225
      Ra: 1.0589008282416912
      b: 7.00634093204911e-05
      Ra_stderr: 0.0003691896438250701
      sources:
      - file: data/processed/step/step.csv
        sha256: d9f3bb9d5c66f3e22fd35f05af27a9d09cc9884992e5b6c01fd1eaee1d5c12c8
  params_file: params.yaml
  parameters:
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
      I_arm_fit: 0.02478924618600534
    friction:
      Cv: 0.00431963884158625
      Cc: 0.008535158734807494
      Cq: 0.0
    motor:
      Ra: 1.0589008282416912
      Kt: 0.0062962395069321225
      Kv: 0.0062962395069321225
      b: 7.00634093204911e-05
      v_max: 12.0
      pwm_max: 255
      pwm_quantise: true
      no_load_rpm: 18200.0
      v_rated: 12.0
      K: 54.62
      tau: 5.88
