# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: smc
mode: paper
values:
  control.smc.delta: 0.3559771473618814
  estimate.bias_psd: 0.019319906229426056
  estimate.edge_var_ratio: 0.2684704405386569
overrides:
  control.smc.delta: 0.3559771473618814
  estimate.bias_psd: 0.019319906229426056
  estimate.edge_var_ratio: 0.2684704405386569
  control.estimator: kalman_model
  control.rest.enabled: false
cost:
  tuned:
    itae_mean: 18.491145730285037
    itae_worst: 36.852991769716354
    rms_v_mean: 1.4101077697572828
    fell_fraction: 0.0
    chatter: 0.0
    iae_mean: 6.213001214130055
    rms_v_after_recovery: 1.0045965206114031
    relay_switches_per_s: 11.490625000000001
    upright_code_frac: 0.9500375
    iae_2s_mean: 3.4634331388342563
    robust_itae: 55.344137500001395
    cost: 141.54433875977628
  paper_gains_as_configured:
    itae_mean: 20.515246248054446
    itae_worst: 32.06651610828298
    rms_v_mean: 6.228114502269228
    fell_fraction: 0.0
    chatter: 0.19073125
    iae_mean: 6.3688195458933965
    rms_v_after_recovery: 6.0640312651166814
    relay_switches_per_s: 21.59375
    upright_code_frac: 0.809075
    iae_2s_mean: 3.227090158067848
    robust_itae: 52.58176235633743
    cost: 383.7333146190881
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
improvement_robust_itae: -0.05253485276784442
improvement_itae_mean: 0.09866323286084677
region_of_attraction:
  roa_deg: 13.0
  grid_step_deg: 0.25
  searched_to_deg: 60.0
  physical_bound_deg: 43.14435876977039
search:
  generations: 15
  evaluations: 288
  seconds: 38.58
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
