# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: pid
mode: tuned
values:
  control.pid.kp: 1.7256193455895248
  control.pid.ki: 2.6344245689641457
  control.pid.kd: 0.15439720773225146
  estimate.bias_psd: 0.3243584978293325
  estimate.edge_var_ratio: 0.03596274535442997
overrides:
  control.pid.kp: 1.7256193455895248
  control.pid.ki: 2.6344245689641457
  control.pid.kd: 0.15439720773225146
  estimate.bias_psd: 0.3243584978293325
  estimate.edge_var_ratio: 0.03596274535442997
  control.estimator: kalman_model
cost:
  tuned:
    itae_mean: 15.093613949424213
    itae_worst: 27.708367070631258
    rms_v_mean: 2.114676241433296
    fell_fraction: 0.0
    chatter: 0.0
    iae_mean: 4.756494140626001
    robust_itae: 42.80198102005547
    cost: 43.0134486441988
  paper_gains_as_configured:
    itae_mean: 21.782122166039798
    itae_worst: 30.000828723036697
    rms_v_mean: 8.528211914586187
    fell_fraction: 0.0
    chatter: 0.415778125
    iae_mean: 5.156957373007073
    robust_itae: 51.782950889076496
    cost: 468.4138970805351
  paper_gains_raw_fd:
    itae_mean: 15.51075456806793
    itae_worst: 44.31128967943254
    rms_v_mean: 5.993216184509273
    fell_fraction: 0.0
    chatter: 0.23459375
    iae_mean: 5.98493291460615
    robust_itae: 59.82204424750047
    cost: 295.01511586595143
improvement_robust_itae: 0.17343487991364237
improvement_itae_mean: 0.3070641219267214
region_of_attraction:
  roa_deg: 21.25
  grid_step_deg: 0.25
  searched_to_deg: 60.0
  physical_bound_deg: 43.30200974109429
search:
  generations: 15
  evaluations: 480
  seconds: 27.78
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
