# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: pd
mode: tuned
values:
  control.pd.kp: 4.034424144809853
  control.pd.kd: 0.5155218151479165
  estimate.bias_psd: 0.04457100647044646
  estimate.edge_var_ratio: 0.2977900392913854
overrides:
  control.pd.kp: 4.034424144809853
  control.pd.kd: 0.5155218151479165
  estimate.bias_psd: 0.04457100647044646
  estimate.edge_var_ratio: 0.2977900392913854
  control.estimator: kalman_model
  control.rest.enabled: true
cost:
  tuned:
    itae_mean: 12.9214438516872
    itae_worst: 26.589729748289784
    rms_v_mean: 1.4267608627035022
    fell_fraction: 0.0
    chatter: 0.0
    iae_mean: 3.5996221921063447
    rms_v_after_recovery: 0.223340795624401
    relay_switches_per_s: 0.6875
    upright_code_frac: 0.9633125
    iae_2s_mean: 1.5471473215811202
    robust_itae: 39.511173599976985
    cost: 73.90770407411375
  paper_gains_as_configured:
    itae_mean: 18.965230226098303
    itae_worst: 41.119151488415646
    rms_v_mean: 3.1329251092930033
    fell_fraction: 0.0
    chatter: 0.037996875
    iae_mean: 8.042369994359412
    rms_v_after_recovery: 0.4954433479552742
    relay_switches_per_s: 2.55
    upright_code_frac: 0.9624124999999999
    iae_2s_mean: 5.206417432268514
    robust_itae: 60.08438171451395
    cost: 209.5040813503663
  paper_gains_raw_fd:
    itae_mean: 18.801528879794514
    itae_worst: 40.04184664427639
    rms_v_mean: 5.825892829977505
    fell_fraction: 0.0
    chatter: 0.219890625
    iae_mean: 6.480761618784757
    rms_v_after_recovery: 2.0591079268316506
    relay_switches_per_s: 37.493750000000006
    upright_code_frac: 0.97664375
    iae_2s_mean: 3.6679346486927322
    robust_itae: 58.84337552407091
    cost: 392.48036204923983
improvement_robust_itae: 0.3424052561993379
improvement_itae_mean: 0.3186771951807982
region_of_attraction:
  roa_deg: 40.25
  grid_step_deg: 0.25
  searched_to_deg: 60.0
  physical_bound_deg: 43.14435876977039
search:
  generations: 15
  evaluations: 384
  seconds: 23.54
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
