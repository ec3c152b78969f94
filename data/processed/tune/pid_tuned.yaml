# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: pid
mode: tuned
values:
  control.pid.kp: 4.5894858064923
  control.pid.ki: 0.13671238014425507
  control.pid.kd: 0.46014525892668356
  estimate.bias_psd: 0.11430927153335618
  estimate.edge_var_ratio: 0.7759263974266657
overrides:
  control.pid.kp: 4.5894858064923
  control.pid.ki: 0.13671238014425507
  control.pid.kd: 0.46014525892668356
  estimate.bias_psd: 0.11430927153335618
  estimate.edge_var_ratio: 0.7759263974266657
  control.estimator: kalman_model
  control.rest.enabled: true
cost:
  tuned:
    itae_mean: 13.149258737919027
    itae_worst: 29.69399343165346
    rms_v_mean: 1.432546739061101
    fell_fraction: 0.0
    chatter: 0.0
    iae_mean: 3.5954926030755043
    rms_v_after_recovery: 0.07392978726063483
    relay_switches_per_s: 0.35624999999999996
    upright_code_frac: 0.97335
    iae_2s_mean: 1.5116364109753437
    robust_itae: 42.84325216957249
    cost: 74.66965793559183
  paper_gains_as_configured:
    itae_mean: 14.880624510579565
    itae_worst: 30.027796200877496
    rms_v_mean: 3.6260730400576278
    fell_fraction: 0.0
    chatter: 0.08765624999999999
    iae_mean: 3.9457964881241407
    rms_v_after_recovery: 1.8120282635839402
    relay_switches_per_s: 3.96875
    upright_code_frac: 0.89783125
    iae_2s_mean: 1.5669908951321196
    robust_itae: 44.90842071145706
    cost: 186.4151285539446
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
improvement_robust_itae: 0.045986220605564676
improvement_itae_mean: 0.11635034345699691
region_of_attraction:
  roa_deg: 35.5
  grid_step_deg: 0.25
  searched_to_deg: 60.0
  physical_bound_deg: 43.14435876977039
search:
  generations: 15
  evaluations: 480
  seconds: 25.84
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
