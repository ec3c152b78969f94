# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: pd
mode: paper
values:
  estimate.bias_psd: 0.023497834935462043
  estimate.edge_var_ratio: 0.05296346801626788
overrides:
  estimate.bias_psd: 0.023497834935462043
  estimate.edge_var_ratio: 0.05296346801626788
  control.estimator: kalman_model
cost:
  tuned:
    itae_mean: 17.836796302496786
    itae_worst: 37.99908517876139
    rms_v_mean: 2.153429650625455
    fell_fraction: 0.0
    chatter: 0.0041218750000000005
    iae_mean: 7.704785614575568
    robust_itae: 55.83588148125818
    cost: 60.17309944632073
  paper_gains_as_configured:
    itae_mean: 20.681216379478222
    itae_worst: 50.34781036962768
    rms_v_mean: 3.4495636255594815
    fell_fraction: 0.0
    chatter: 0.050525
    iae_mean: 8.246329497943622
    robust_itae: 71.0290267491059
    cost: 121.89898311166183
  paper_gains_raw_fd:
    itae_mean: 20.00206746378707
    itae_worst: 49.08081831955831
    rms_v_mean: 5.207670950363784
    fell_fraction: 0.0
    chatter: 0.170575
    iae_mean: 6.632471035857115
    robust_itae: 69.08288578334538
    cost: 240.17865287838177
improvement_robust_itae: 0.21390051311718095
improvement_itae_mean: 0.13753640137936607
region_of_attraction:
  roa_deg: 40.5
  grid_step_deg: 0.25
  searched_to_deg: 60.0
  physical_bound_deg: 43.30200974109429
search:
  generations: 15
  evaluations: 192
  seconds: 12.09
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
