# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: smc
mode: paper
values:
  control.smc.delta: 0.2383447762904773
  estimate.bias_psd: 0.01353007662897639
  estimate.edge_var_ratio: 1.0620897278524999
overrides:
  control.smc.delta: 0.2383447762904773
  estimate.bias_psd: 0.01353007662897639
  estimate.edge_var_ratio: 1.0620897278524999
  control.estimator: kalman_model
  control.rest.enabled: false
cost:
  tuned:
    itae_mean: 17.173623216753974
    itae_worst: 38.6188813589223
    rms_v_mean: 1.123997740360835
    fell_fraction: 0.0
    chatter: 0.0
    iae_mean: 6.0333069427461385
    rms_v_after_recovery: 0.6710283692808212
    relay_switches_per_s: 17.353125
    upright_code_frac: 0.976475
    iae_2s_mean: 3.4774450728536994
    robust_itae: 55.792504575676276
    cost: 141.31115199959456
  paper_gains_as_configured:
    itae_mean: 19.648173669061393
    itae_worst: 34.14044689633832
    rms_v_mean: 6.0431216025948
    fell_fraction: 0.0
    chatter: 0.17713125000000002
    iae_mean: 6.256534212651966
    rms_v_after_recovery: 5.492218902283195
    relay_switches_per_s: 19.4875
    upright_code_frac: 0.8338687499999999
    iae_2s_mean: 3.2287534301266287
    robust_itae: 53.78862056539971
    cost: 364.0878153510238
  paper_gains_raw_fd:
    itae_mean: 16.833456058496992
    itae_worst: 39.13992348243288
    rms_v_mean: 5.14845101751687
    fell_fraction: 0.0
    chatter: 0.13796250000000002
    iae_mean: 6.073552640401173
    rms_v_after_recovery: 2.1407107638611773
    relay_switches_per_s: 40.76875
    upright_code_frac: 0.9750125000000001
    iae_2s_mean: 3.613669914577689
    robust_itae: 55.97337954092987
    cost: 309.0153555728471
improvement_robust_itae: -0.037254794586897955
improvement_itae_mean: 0.1259430262571386
region_of_attraction:
  roa_deg: 20.0
  grid_step_deg: 0.25
  searched_to_deg: 60.0
  physical_bound_deg: 43.14435876977039
search:
  generations: 15
  evaluations: 288
  seconds: 16.3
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
