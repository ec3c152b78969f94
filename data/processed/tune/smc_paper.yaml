# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)
controller: smc
mode: paper
values:
  control.smc.delta: 0.19074916118981433
  estimate.bias_psd: 0.041375346019717915
  estimate.edge_var_ratio: 0.057635979570806885
overrides:
  control.smc.delta: 0.19074916118981433
  estimate.bias_psd: 0.041375346019717915
  estimate.edge_var_ratio: 0.057635979570806885
  control.estimator: kalman_model
cost:
  tuned:
    itae_mean: 15.119404429909622
    itae_worst: 32.780874195371574
    rms_v_mean: 1.9645409102440912
    fell_fraction: 0.0
    chatter: 0.0025281249999999996
    iae_mean: 5.703281027798848
    robust_itae: 47.900278625281196
    cost: 50.624857716305605
  paper_gains_as_configured:
    itae_mean: 17.950230871189213
    itae_worst: 41.6661554910619
    rms_v_mean: 4.090789415677989
    fell_fraction: 0.0
    chatter: 0.08609375
    iae_mean: 6.128070687893052
    robust_itae: 59.61638636225111
    cost: 146.11921530381892
  paper_gains_raw_fd:
    itae_mean: 20.786411935174907
    itae_worst: 47.77152454054628
    rms_v_mean: 4.238009310429639
    fell_fraction: 0.0
    chatter: 0.069784375
    iae_mean: 6.703175406984483
    robust_itae: 68.55793647572119
    cost: 138.76611240676414
improvement_robust_itae: 0.19652495650740276
improvement_itae_mean: 0.15770418005169906
region_of_attraction:
  roa_deg: 34.5
  grid_step_deg: 0.25
  searched_to_deg: 60.0
  physical_bound_deg: 43.30200974109429
search:
  generations: 15
  evaluations: 288
  seconds: 20.59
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
