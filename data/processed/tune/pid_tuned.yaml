# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: pid
mode: tuned
values:
  control.pid.kp: 7.537984678408356
  control.pid.ki: 0.26123170244588106
  control.pid.kd: 0.6501344696063371
  estimate.bias_psd: 0.1764550874038033
  estimate.edge_var_ratio: 1.5864883377106933
overrides:
  control.pid.kp: 7.537984678408356
  control.pid.ki: 0.26123170244588106
  control.pid.kd: 0.6501344696063371
  estimate.bias_psd: 0.1764550874038033
  estimate.edge_var_ratio: 1.5864883377106933
  control.estimator: kalman_model
  control.rest.enabled: true
cost:
  tuned:
    itae_mean: 14.178800023038619
    itae_worst: 27.268961626143238
    rms_v_mean: 1.650585269906426
    fell_fraction: 0.0
    chatter: 0.00019062499999999998
    iae_mean: 3.8017568138386704
    rms_v_after_recovery: 0.13672379727439374
    relay_switches_per_s: 0.26875
    upright_code_frac: 0.96995
    iae_2s_mean: 1.5242976846799707
    robust_itae: 41.44776164918186
    cost: 74.39201184251584
  paper_gains_as_configured:
    itae_mean: 14.580302506777535
    itae_worst: 31.91328351257158
    rms_v_mean: 3.553686731863837
    fell_fraction: 0.0
    chatter: 0.083740625
    iae_mean: 3.8910108009165274
    rms_v_after_recovery: 1.6900076067646408
    relay_switches_per_s: 3.703125
    upright_code_frac: 0.9033499999999999
    iae_2s_mean: 1.5642719941600038
    robust_itae: 46.49358601934912
    cost: 182.55965814338197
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
improvement_robust_itae: 0.10852732177009006
improvement_itae_mean: 0.027537321914430812
region_of_attraction:
  roa_deg: 30.75
  grid_step_deg: 0.25
  searched_to_deg: 60.0
  physical_bound_deg: 43.14435876977039
search:
  generations: 15
  evaluations: 480
  seconds: 57.55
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
