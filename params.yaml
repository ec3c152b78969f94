# Every default of the pipeline. Units: SI (kg, m, s, rad, V, ohm, N m) unless a
# key's name says otherwise (_deg, _hz, _ms). Values are the paper's rig
# (docs/model.md sections 1-4) unless noted.
# pipeline/defaults.yaml is this file as shipped in the package (what `rwp` reads outside the
# project); after editing here: cp params.yaml pipeline/defaults.yaml (a test checks they agree).

plant:               # geometry and masses (docs/model.md section 1)
  m1: 0.21           # wheel 1 mass [kg] (the heavier end: upright = wheel 1 up)
  r1: 0.11           # wheel 1 radius [m]
  m2: 0.13           # wheel 2 mass [kg]
  r2: 0.10           # wheel 2 radius [m]
  mp: 0.16           # rod mass [kg]
  l: 0.5             # rod length [m], pivot at its centre
  g: 9.81            # gravity [m/s^2]
  I_arm_fit: 0.0     # identified rod inertia, wheels' spin excluded [kg m^2]; 0 = from the masses

friction:            # paper eq. 8, Karnopp stick zone (docs/model.md section 3)
  Cv: 0.0031         # viscous [N m s/rad]
  Cc: 0.011          # Coulomb [N m]
  Cq: 0.0            # quadratic drag [N m s^2/rad^2], torque Cq thd |thd| (paper: none)

motor:               # both motors are the same part (Akiyama AK555/390ML)
  Ra: 1.06           # armature resistance [ohm]
  Kt: 0.0063         # torque constant [N m/A]
  Kv: 0.0063         # back-EMF constant [V s/rad]
  b: 0.0             # wheel bearing drag [N m s/rad] (0 = none)
  v_max: 12.0        # supply and firmware clamp [V]
  pwm_max: 255       # PWM full scale; V = v_max * pwm / pwm_max
  pwm_quantise: true # round the command to whole PWM counts
  no_load_rpm: 18200 # rated no-load speed at v_rated (gives Kv)
  v_rated: 12.0      # [V]
  K: 54.62           # step-response gain of ref. [13] [rad/(V s)]
  tau: 5.88          # step-response time constant of ref. [13] [s]

sensor:              # Vishay Spectrol 533 multi-turn pot on the Uno's ADC (docs/model.md section 7)
  adc_bits: 10
  pot_turns: 3       # 3, 5 or 10
  upright_counts: 512.0  # ADC value at upright; .0 = a code's centre, .5 = an edge
  noise_counts: 0.0  # Gaussian noise before quantisation [counts, 1 sigma]

control:
  rate_hz: 500               # controller rate (zero-order hold between samples)
  thdd: model                # thdd_hat source: model | estimate | zero (docs/model.md section 5)
  estimator: fd              # rate source with ADC sensing: fd (finite differences) | kalman
  fd_cutoff_hz: 0.0          # first-order low-pass on fd rates [Hz]; 0 = raw
  allocation: equal_torque   # equal_torque | equal_accel | weighted | wheel1 | wheel2
  weight: 0.5                # wheel 1's share for `weighted`
  voltage_law: firmware      # firmware: V = T Ra/Kt (eqs. 36-37); full: + Kv w (eqs. 6-7)
  pd:                        # nonlinear PD, paper eq. 15
    kp: 15.0
    kd: 15.0
  smc:                       # sliding mode, paper eqs. 21-35
    eta: 10.0
    gamma: 2.0
    delta: 0.1               # boundary layer [rad/s]; not given by the paper
  pid:                       # baseline of ref. [13]; gains not published (docs/model.md section 5)
    kp: 30.0
    ki: 1.0
    kd: 2.0
    feedforward: false       # add gravity/friction compensation
    integ_max: 1.0           # anti-windup clamp on int(e) [rad s]
  lqr:                       # ours, not the paper's: LQR on the identified linearisation (docs/model.md section 12)
    # K minimises int (q_theta theta^2 + q_theta_dot thd^2 + r u^2) dt on the rod's (theta, thd) with
    # the wheel demand u [N m] as input; design choices by Bryson's rule, 1 / (largest value)^2:
    q_theta: 131.3           # [1/rad^2]: 1 / (5 deg)^2, the trials' hold angle
    q_theta_dot: 0.0         # [s^2/rad^2]: the rate is left to the Riccati solution
    r: 49.15                 # [1/(N m)^2]: 1 / (0.1426 N m)^2, both motors' stall torque at 12 V (2 Kt v_max / Ra)
  rest:                      # motors off inside the upright code, where Coulomb friction holds the rod
    enabled: false           # the paper's laws as published; `rwp tune --mode tuned` turns it on
    enter_periods: 1         # periods in the upright code (and slower than max_rate) before resting
    exit_periods: 5          # periods outside it before driving again: ADC noise at a code edge is no move
    max_rate: 0.05           # |thd_hat| below which the rod may rest [rad/s]
    max_offset_counts: 0.4   # the law's angle within this of the code's centre to rest [counts]
    flicker_periods: 250     # resting, the ADC's readings are checked in blocks of this many periods
    flicker_max: 15          # this many outside the code in a block: too near an edge, drive again (0: never)

sim:
  model: lagrange        # lagrange (physical) | paper (eq. 1 as printed; erratum)
  sensing: ideal         # ideal | adc
  dt: 0.001              # RK4 step [s] (the paper's)
  duration: 10.0         # [s] (Tables 1-2 use 10 s)
  theta0_deg: 5.0        # initial angle [deg]
  settle_band_deg: 1.0   # settling band [deg]
  fall_limit_deg: 90.0   # a run beyond this has fallen over [deg]
  seed: 1                # sensor-noise generator
  recovery_s: 5.0        # relay switches, RMS V and upright-code share are counted from here [s]

tune:                # robust retuning (rwp tune)
  estimator: kalman_model  # the estimator tuned with the gains (fd | kalman | kalman_model)
  # The answer is settled on validation draws that do not depend on `seed` (docs/model.md
  # section 5.1): a global search on their first replicates, a descent on a fixed log grid, and
  # the gentlest value within one standard error of the least cost; a second search, seeded by
  # `seed` on draws of its own, checks it.
  draws: 16          # Monte Carlo draws per candidate of the check search (seeded by `seed`)
  seed: 1            # the check search's seed
  budget: 8          # generations of the global search (the check search: half as many)
  popsize: 4         # population = popsize x number of tuned parameters
  validation:
    draws: 256       # replicates x a scrambled Sobol' sequence: the cost the answer is settled and reported on
    replicates: 8    # independent scrambles: the cost's Monte Carlo standard error from their spread
    seed: 7919       # the validation draws' (and the global search's) seed
    search_replicates: 1  # the global search runs on the first replicates (32 draws each)
    shortlist: 6     # the global search's best grid nodes validated (the check's: 2)
  theta0_range_deg: [2.0, 10.0]   # initial angles, both signs
  noise_counts_range: [0.0, 0.3]  # ADC noise drawn per trial [counts, 1 sigma]: not identified
  weights:           # J = itae_mean mean + itae_tail CVaR10% + rms_v RMS + fall + chatter terms
    itae_mean: 1.0
    itae_tail: 1.0   # the mean of the worst 10 % of the draws' ITAE (CVaR)
    rms_v: 0.1        # a tie-breaker: "no higher RMS voltage" is checked, ITAE is the aim
    fall: 1000.0
    fall_itae: 500.0 # ITAE charged to a draw that falls over [deg s^2]
    chatter: 1000.0
    sat_tol: 0.02    # fraction of periods at the voltage limit tolerated (the first push)
    # from sim.recovery_s on, what the hardware feels: 1 V RMS ~ 10 deg s^2 of ITAE, 10 relay
    # switches/s ~ 5, a 5% miss of the upright code ~ 1
    rms_v_after_recovery: 10.0   # per V
    relay_switches_per_s: 0.5    # per switch/s (both motors)
    upright_miss: 20.0           # per unit of (1 - upright_code_frac)
    iae_2s: 20.0                 # per deg s of IAE over the first 2 s: the recovery stays quick
  prior:             # 1-sigma uncertainty when no identification is given (relative)
    Cv_rel: 0.10
    Cc_rel: 0.10
    inertia_rel: 0.02
    torque_rel: 0.05

identify:            # how the fits run (pipeline/identify; rwp fit friction|motor)
  friction:
    dt: 0.001            # model RK4 step [s] (the simulator's)
    rest_check_s: 1.0    # the recording's last stretch must be at rest [s]
    settle_margin_s: 0.1 # samples kept after the rod stops [s]
    max_nfev: 200        # evaluations before "did not converge"
    rel_step: 0.001      # relative finite-difference step of the Jacobian
    hac_lag_s: 0.05      # Bartlett window of the residuals' correlation for stderr [s]
    model: auto          # auto (vc and vcq fitted, chosen by BIC + residual pattern) | vc | vcq
    pendulum_G_over_I: 0.0 # a plain pendulum (no wheels) given directly: G/I [1/s^2], with pendulum_I;
    pendulum_I: 0.0        # its I [kg m^2]. Both 0 = the 2-RWP: G and the wheel hypotheses from plant masses
  motor:
    min_settle_taus: 3.0 # a step must run this many time constants [-]
    max_nfev: 200
    model: auto          # auto (BIC among first | electrical | current_limit) or one of them
  ra_measured: 0.0       # ohmmeter reading across the tested motor [ohm]; 0 = none

synth:               # `rwp synth`: drop and step recordings simulated from virtual_rig.truth (stands in for capture)
  seed: 7
  drops:
    theta0_deg: [90.0, 75.0, 105.0]
    duration_s: 30.0
    rate_hz: 500.0
    t_release_s: 0.5
    offset_deg: 0.4      # calibration error of the recorded angle [deg]
    pot_turns: 3.0
    noise_counts: 0.3
    wheels: free         # free | locked
  steps:
    wheel: 2
    volts: [6.0, 9.0]
    t_step_s: 1.0
    dead_time_s: 0.02
    duration_s: 40.0
    rate_hz: 100.0
    noise_rad_s: 2.0

estimate:            # angle/rate estimators (pipeline/estimate/)
  # Process noise by maximum likelihood on the innovations of a 90 deg drop test on the
  # virtual rig (3-turn pot, 500 Hz): `rwp estimate tune --virtual-drop 90 --out
  # data/processed/estimator.json`. The likelihood sums only samples whose ADC code changes
  # within 0.2 s (at rest the quantisation error is a constant, not white); closed-loop
  # trials are not used (the rod hovers at a code edge, where it is not white either).
  # Measurement noise: sensor step^2/12 + (sensor.noise_counts step)^2.
  jerk_psd: 29.0            # kinematic: white jerk [rad^2/s^5]
  bias_psd: 1.0             # model-aided: random-walk disturbance acceleration [rad^2/s^5]
  accel_psd: 0.031          # model-aided: white acceleration on thd [rad^2/s^3]
  # The loop's fixed-gain form (pipeline/estimate/loop.py). Not from data: chosen by the
  # in-loop scan (paper's PD and SMC, 3 calibrations x 3 initial angles).
  deadzone: true            # correct only by how far the prediction leaves the code's cell
  edge_var_ratio: 0.1       # measurement variance of that update, over step^2/12
  law_uses_estimate: true   # the law sees the estimator's angle, not the ADC's
  friction_in_prediction: true  # model-aided: predict with friction (eq. 8) and its stick zone

rig:                 # capture from the rig (pipeline/rig, firmware/PROTOCOL.md)
  port: sim          # sim = the virtual rig; a serial port (e.g. /dev/ttyACM0) captures from hardware
  speed: 0           # virtual rig pace for the pipeline: N x real time, 0 = as fast as the link drains
  seed: 1            # virtual rig's sensor noise and operator (seeded: repeatable recordings)
  engine: python     # virtual rig: python (Python firmware model) | firmware (build/rwp.elf in simavr)
  drop:
    duration_s: 20.0 # [s] (firmware maximum 60 s)
    hold_deg: 90.0   # where the rod is held before release [deg from upright]
    file: ""         # hardware: an earlier raw recording to use instead of capturing again
  step:
    motor: 2         # the paper's step test was on a wheel of wheel 2's inertia (docs/model.md section 4)
    volts: 6.0       # [V]
    pre_s: 1.0       # 0 V lead-in [s]
    duration_s: 40.0 # [s]; about 6 time constants
    file: ""
  trial:
    controller: smc
    duration_s: 10.0
    window_deg: 10.0 # start window [deg]
    hold_deg: 5.0    # virtual operator's hold angle [deg]

virtual_rig:         # the virtual rig (rwp rig sim); its design model is the nominal values above
  rig_id: VRIG-01    # at most 8 ASCII characters; VRIG* tells the host it is virtual
  pulses_per_rev: 16 # simulated tachometer pulses per wheel revolution (a slotted disc)
  operator:          # the simulated operator
    drop_hold_deg: 90.0
    trial_hold_deg: 5.0
    jitter_deg: 0.5  # 1-sigma scatter of the hold angle [deg]
    release_ms: 1000 # drop: let go this long after the mode starts [ms]
  truth:             # the hidden true rig that identification should recover (not the paper's values)
    plant:
      mp: 0.17       # rod mass [kg] (paper 0.16)
    friction:
      Cv: 0.0042     # [N m s/rad] (paper 0.0031)
      Cc: 0.0085     # [N m] (paper 0.011)
      Cq: 0.0        # [N m s^2/rad^2] (no aerodynamic drag: the fit must pick vc or find Cq ~ 0)
    motor:
      b: 7.0e-5      # wheel bearing drag [N m s/rad] (paper-implied 7.1e-5; docs/model.md section 4)
    sensor:
      noise_counts: 0.2  # ADC noise [counts, 1 sigma]
  faults:            # rig faults to inject (rwp rig check must catch each); all off = a healthy rig
    motor1_reversed: false   # motor 1 wired backwards
    motor2_reversed: false
    relay1_stuck: false      # motor 1's direction relay never switches (stays positive)
    relay2_stuck: false
    pot_reversed: false      # the pot reads backwards (code -> 1023 - code)
    adc_noise_counts: 0.0    # extra ADC noise [counts, 1 sigma]
    link_loss: 0.0           # share of telemetry frames lost on the link
    link_corrupt: 0.0        # share of telemetry frames with a flipped bit (rejected)
    firmware: ""             # firmware version the rig reports ("" = its own)
    protocol: 0              # protocol version it reports (0 = its own)

report:              # rwp report
  # The previous fit, for the report's re-fit section (a rebuilt rig): before re-fitting, save
  # copies of data/processed/friction.json and motor.json (e.g. under data/previous_fit/) and name
  # them here; the sims stage then runs the retuned laws on that model, and the
  # report shows old against new values, their significance, both models' indices and whether to
  # retune. Naming the current fits (the default) means "no re-fit": the section is left out.
  previous_fit:
    friction: data/processed/friction.json
    motor: data/processed/motor.json
