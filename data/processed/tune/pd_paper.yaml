# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: pd
mode: paper
values:
  estimate.bias_psd: 0.15932648543560632
  estimate.edge_var_ratio: 2.116404029403932
overrides:
  estimate.bias_psd: 0.15932648543560632
  estimate.edge_var_ratio: 2.116404029403932
  control.estimator: kalman_model
cost:
  tuned:
    itae_mean: 20.147982566438415
    itae_worst: 35.253304873816894
    rms_v_mean: 2.2786115674643947
    fell_fraction: 0.0
    chatter: 0.00019062499999999993
    iae_mean: 8.493194394917726
    robust_itae: 55.40128744025531
    cost: 55.81977359700175
  paper_gains_as_configured:
    itae_mean: 21.44536243276238
    itae_worst: 39.58476493349366
    rms_v_mean: 5.466491159846909
    fell_fraction: 0.0
    chatter: 0.18150625
    iae_mean: 8.384381428252723
    robust_itae: 61.03012736625604
    cost: 243.0830264822407
  paper_gains_raw_fd:
    itae_mean: 17.90266341750477
    itae_worst: 44.05097463688103
    rms_v_mean: 5.842054443285997
    fell_fraction: 0.0
    chatter: 0.221165625
    iae_mean: 6.317002952985975
    robust_itae: 61.9536380543858
    cost: 283.7034684987144
improvement_robust_itae: 0.0922305125175431
improvement_itae_mean: 0.06049698951890592
region_of_attraction:
  roa_deg: 40.5
  grid_step_deg: 0.25
  searched_to_deg: 60.0
  physical_bound_deg: 43.30200974109429
search:
  generations: 15
  evaluations: 192
  seconds: 11.83
  budget: 15
  popsize: 6
  seed: 1
draws:
  n: 64
  seed: 1
  uncertainty:
    Cv: 1.340837057530717e-05
    Cc: 2.0350601344743992e-05
    inertia_rel: 7.546571588477999e-05
    torque_rel: 9.111614473679547e-05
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
provenance:
  source: simulation (virtual rig model)
  model: lagrange
  sensing: adc
  estimator: kalman_model
  allocation: equal_torque
  rate_hz: 500.0
  identified:
    friction:
      Cv: 0.004318912927072415
      Cv_stderr: 1.340837057530717e-05
      Cc: 0.008534561849048248
      Cc_stderr: 2.0350601344743992e-05
      I: 0.02478931024147496
      I_stderr: 1.870743043662816e-06
      wheels: free
      sources:
      - file: data/processed/drop/drop.csv
        sha256: 361aacb11429a22dbd3ffb22de09b4e1c4b0e51934172ee7d87fca45a835a2a1
    motor:
      K: 55.30503878355244
      tau: 6.029181703416568
      Kt: 0.0062962395069321225
      Ra: 1.0559942532567834
      b: 7.026841622321697e-05
      Ra_stderr: 9.621812522096933e-05
      sources:
      - file: data/processed/step/step.csv
        sha256: d5a6692477f998b57ee49582f98538118b8234f7bf506b6385e216afee004616
