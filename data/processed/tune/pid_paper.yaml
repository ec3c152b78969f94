# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: pid
mode: paper
values:
  estimate.bias_psd: 0.010347527293336337
  estimate.edge_var_ratio: 3.077024373735845
overrides:
  estimate.bias_psd: 0.010347527293336337
  estimate.edge_var_ratio: 3.077024373735845
  control.estimator: kalman_model
  control.rest.enabled: false
cost:
  tuned:
    itae_mean: 15.340871521549024
    itae_worst: 31.642075792288068
    rms_v_mean: 2.0342800050447516
    fell_fraction: 0.0
    chatter: 0.0048718749999999995
    iae_mean: 3.9314297114205177
    rms_v_after_recovery: 0.8608043225446846
    relay_switches_per_s: 9.887500000000001
    upright_code_frac: 0.97821875
    iae_2s_mean: 1.4920938097363812
    robust_itae: 46.982947313837094
    cost: 95.88754473451604
  paper_gains_as_configured:
    itae_mean: 21.84961923432744
    itae_worst: 29.6635124854939
    rms_v_mean: 8.551983593917686
    fell_fraction: 0.0
    chatter: 0.41889999999999994
    iae_mean: 5.15253646093554
    rms_v_after_recovery: 8.503401760513897
    relay_switches_per_s: 24.012500000000003
    upright_code_frac: 0.66943125
    iae_2s_mean: 1.6671788654131598
    robust_itae: 51.513131719821345
    cost: 608.2635499926153
  paper_gains_raw_fd:
    itae_mean: 17.551077295313714
    itae_worst: 44.352814039856334
    rms_v_mean: 6.0508795958740595
    fell_fraction: 0.0
    chatter: 0.2385625
    iae_mean: 6.3615059094386215
    rms_v_after_recovery: 2.48865040878896
    relay_switches_per_s: 58.37500000000001
    upright_code_frac: 0.9679562500000001
    iae_2s_mean: 3.7572661551113047
    robust_itae: 61.903891335170044
    cost: 430.93168148487314
improvement_robust_itae: 0.0879423217874582
improvement_itae_mean: 0.2978883816223521
region_of_attraction:
  roa_deg: 36.5
  grid_step_deg: 0.25
  searched_to_deg: 60.0
  physical_bound_deg: 43.14435876977039
search:
  generations: 15
  evaluations: 192
  seconds: 24.02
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
