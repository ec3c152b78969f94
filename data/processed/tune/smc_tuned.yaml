# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: smc
mode: tuned
values:
  control.smc.eta: 6.50448533456314
  control.smc.gamma: 10.441945578950378
  control.smc.delta: 0.04230329260540969
  estimate.bias_psd: 0.06830561475607683
  estimate.edge_var_ratio: 0.8696910846609598
overrides:
  control.smc.eta: 6.50448533456314
  control.smc.gamma: 10.441945578950378
  control.smc.delta: 0.04230329260540969
  estimate.bias_psd: 0.06830561475607683
  estimate.edge_var_ratio: 0.8696910846609598
  control.estimator: kalman_model
  control.rest.enabled: true
cost:
  tuned:
    itae_mean: 14.544242790304542
    itae_worst: 29.88149933279351
    rms_v_mean: 1.573499914818663
    fell_fraction: 0.0
    chatter: 0.001934375
    iae_mean: 3.9978468148153907
    rms_v_after_recovery: 0.21234780165860376
    relay_switches_per_s: 0.6625
    upright_code_frac: 0.9750624999999999
    iae_2s_mean: 1.6886211958310557
    robust_itae: 44.425742123098054
    cost: 83.24336904778707
  paper_gains_as_configured:
    itae_mean: 15.642959214149094
    itae_worst: 40.682516107869226
    rms_v_mean: 2.1370701368054554
    fell_fraction: 0.0
    chatter: 0.005925
    iae_mean: 5.5821689393241805
    rms_v_after_recovery: 0.3081896174743978
    relay_switches_per_s: 0.84375
    upright_code_frac: 0.9639499999999999
    iae_2s_mean: 3.2092845614125354
    robust_itae: 56.32547532201832
    cost: 130.87464473869355
  paper_gains_raw_fd:
    itae_mean: 16.82965462822284
    itae_worst: 39.17968766947147
    rms_v_mean: 5.138196089908683
    fell_fraction: 0.0
    chatter: 0.1373375
    iae_mean: 6.067214343916504
    rms_v_after_recovery: 2.088556306605996
    relay_switches_per_s: 40.31875
    upright_code_frac: 0.97533125
    iae_2s_mean: 3.6161804440647662
    robust_itae: 56.00934229769431
    cost: 307.7225838540405
improvement_robust_itae: 0.2112673373973023
improvement_itae_mean: 0.07023712130188009
region_of_attraction:
  roa_deg: 40.25
  grid_step_deg: 0.25
  searched_to_deg: 60.0
  physical_bound_deg: 43.14435876977039
search:
  generations: 15
  evaluations: 480
  seconds: 40.88
  budget: 15
  popsize: 6
  seed: 1
draws:
  n: 64
  seed: 1
  uncertainty:
    Cv: 1.2050952794312696e-05
    Cc: 1.932594556224016e-05
    inertia_rel: 7.92526842792973e-05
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
      I_stderr: 1.9646143015012558e-06
      wheels: free
      sources:
      - file: data/processed/drop/drop.csv
        sha256: 361aacb11429a22dbd3ffb22de09b4e1c4b0e51934172ee7d87fca45a835a2a1
      model: vc
      Cq: 0.0
      Cq_stderr: 0.0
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
        sha256: d5a6692477f998b57ee49582f98538118b8234f7bf506b6385e216afee004616
  params_file: params.yaml
