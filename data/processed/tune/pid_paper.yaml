# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: pid
mode: paper
values:
  estimate.bias_psd: 0.3617757995535743
  estimate.edge_var_ratio: 2.019645795504822
overrides:
  estimate.bias_psd: 0.3617757995535743
  estimate.edge_var_ratio: 2.019645795504822
  control.estimator: kalman_model
cost:
  tuned:
    itae_mean: 18.981718904436928
    itae_worst: 37.81040310592175
    rms_v_mean: 3.175200226081315
    fell_fraction: 0.0
    chatter: 0.004884375
    iae_mean: 4.6300469265387605
    robust_itae: 56.79212201035868
    cost: 61.99401703296681
  paper_gains_as_configured:
    itae_mean: 22.617581641667044
    itae_worst: 35.63228708705478
    rms_v_mean: 7.054145435737354
    fell_fraction: 0.0
    chatter: 0.35765625
    iae_mean: 5.315308923447976
    robust_itae: 58.24986872872182
    cost: 416.61153327229556
  paper_gains_raw_fd:
    itae_mean: 20.767273313060713
    itae_worst: 49.45078078004428
    rms_v_mean: 5.391601840794454
    fell_fraction: 0.0
    chatter: 0.18385
    iae_mean: 6.862340578096966
    robust_itae: 70.218054093105
    cost: 254.60721427718448
improvement_robust_itae: 0.025025751133484597
improvement_itae_mean: 0.16075382394252002
region_of_attraction:
  roa_deg: 30.5
  grid_step_deg: 0.25
  searched_to_deg: 60.0
  physical_bound_deg: 43.30200974109429
search:
  generations: 15
  evaluations: 192
  seconds: 13.02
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
