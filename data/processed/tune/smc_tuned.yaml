# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: smc
mode: tuned
values:
  control.smc.eta: 7.850679681942541
  control.smc.gamma: 9.179407941028398
  control.smc.delta: 0.012240036570898503
  estimate.bias_psd: 0.010364230396911932
  estimate.edge_var_ratio: 2.160271634632489
overrides:
  control.smc.eta: 7.850679681942541
  control.smc.gamma: 9.179407941028398
  control.smc.delta: 0.012240036570898503
  estimate.bias_psd: 0.010364230396911932
  estimate.edge_var_ratio: 2.160271634632489
  control.estimator: kalman_model
  control.rest.enabled: true
cost:
  tuned:
    itae_mean: 15.30478583251207
    itae_worst: 31.405010720971788
    rms_v_mean: 1.495286471772937
    fell_fraction: 0.0
    chatter: 0.0
    iae_mean: 4.089653088835698
    rms_v_after_recovery: 0.1282331957207335
    relay_switches_per_s: 0.26875000000000004
    upright_code_frac: 0.9781500000000001
    iae_2s_mean: 1.6691191732186865
    robust_itae: 46.709796553483855
    cost: 82.0954156222422
  paper_gains_as_configured:
    itae_mean: 14.923847535107123
    itae_worst: 33.36114083200621
    rms_v_mean: 2.187560102572987
    fell_fraction: 0.0
    chatter: 0.008271875000000001
    iae_mean: 5.461008826830549
    rms_v_after_recovery: 0.40620491009793486
    relay_switches_per_s: 1.05625
    upright_code_frac: 0.96343125
    iae_2s_mean: 3.207423266330747
    robust_itae: 48.28498836711333
    cost: 126.24563380496492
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
improvement_robust_itae: 0.0326228061121856
improvement_itae_mean: -0.02552547501633362
region_of_attraction:
  roa_deg: 40.25
  grid_step_deg: 0.25
  searched_to_deg: 60.0
  physical_bound_deg: 43.14435876977039
search:
  generations: 15
  evaluations: 480
  seconds: 24.95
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
