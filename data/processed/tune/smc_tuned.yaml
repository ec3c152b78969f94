# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: smc
mode: tuned
values:
  control.smc.eta: 10.216712072422498
  control.smc.gamma: 14.29296005066592
  control.smc.delta: 0.28414490899277883
  estimate.bias_psd: 0.07414575493993855
  estimate.edge_var_ratio: 0.6076495003737863
overrides:
  control.smc.eta: 10.216712072422498
  control.smc.gamma: 14.29296005066592
  control.smc.delta: 0.28414490899277883
  estimate.bias_psd: 0.07414575493993855
  estimate.edge_var_ratio: 0.6076495003737863
  control.estimator: kalman_model
cost:
  tuned:
    itae_mean: 14.971527489898687
    itae_worst: 25.996185458969613
    rms_v_mean: 2.566928158026509
    fell_fraction: 0.0
    chatter: 0.0
    iae_mean: 3.9594107077922587
    robust_itae: 40.9677129488683
    cost: 41.22440576467095
  paper_gains_as_configured:
    itae_mean: 19.75539641248423
    itae_worst: 33.41675692125013
    rms_v_mean: 5.8998716032338905
    fell_fraction: 0.0
    chatter: 0.17162500000000003
    iae_mean: 6.270117779140607
    robust_itae: 53.172153333734364
    cost: 225.38714049405777
  paper_gains_raw_fd:
    itae_mean: 17.589740480312674
    itae_worst: 43.42421609591248
    rms_v_mean: 5.154302683374856
    fell_fraction: 0.0
    chatter: 0.13931875
    iae_mean: 6.188172088169765
    robust_itae: 61.013956576225155
    cost: 200.84813684456265
improvement_robust_itae: 0.22952691624627364
improvement_itae_mean: 0.24215504577586833
region_of_attraction:
  roa_deg: 40.5
  grid_step_deg: 0.25
  searched_to_deg: 60.0
  physical_bound_deg: 43.30200974109429
search:
  generations: 15
  evaluations: 480
  seconds: 27.53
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
