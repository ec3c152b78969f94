"""One control period of the firmware: rate estimate, law, allocation, volts, PWM.

The controller's numbers (gains, its design model, the estimator, the drive)
travel as one float array (layout below) so that the compiled closed loop runs
a single trajectory or a batch with per-trajectory gains. The design model is
separate from the plant the simulator integrates: a Monte Carlo varies the
plant while the controller keeps its model, as on the rig.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Protocol, Sequence

import numpy as np
from numpy.typing import NDArray

from pipeline._jitcache import kernel
from pipeline.control.allocation import CODES as ALLOC_CODES
from pipeline.control.allocation import allocate
from pipeline.control.laws import friction_hat, lqr_law, pid_integrate, pid_law, pd_law, smc_law, smc_sigma
from pipeline.control.voltage import torque_to_volts, volts_to_pwm
from pipeline.model.params import CONTROLLERS, THDD_SOURCES, Control, Params, Rest
from pipeline.errors import UserError

# Controller vector layout.
LAW, GAIN0, GAIN1, GAIN2, GAIN3, INTEG_MAX = 0, 1, 2, 3, 4, 5
G_HAT, IEQ_HAT, CV_HAT, CC_HAT, J1_HAT, J2_HAT, C1, C2 = 6, 7, 8, 9, 10, 11, 12, 13
RAKT1, RAKT2, KV1_HAT, KV2_HAT, VLAW, VMAX, PWM_MAX, PWM_Q = 14, 15, 16, 17, 18, 19, 20, 21
ALLOC, WEIGHT, THDD_SRC, SENSING, RATE_SRC, LP_A, N_SUB, TS = 22, 23, 24, 25, 26, 27, 28, 29
Q_CAL, C0_CAL = 30, 31
KF_F, KF_B, KF_K = 32, 41, 44  # 3x3 row-major, 3, 3
KF_THETA = 47  # 1: the law uses the estimator's angle x0 instead of the quantised one
KF_DZ = 48  # half-width of the innovation dead zone [rad] (0: linear update)
KF_CV, KF_CC = 49, 50  # friction in the prediction, (Cv, Cc) / I_rod [1/s, rad/s^2] (0: none)
# Rest inside the upright code (params.Rest): on/off, the zone's and the far edge's half-widths
# [rad], periods to enter and to leave, the largest rate that may rest [rad/s]
REST_ON, REST_HALF, REST_FAR, REST_ENTER, REST_EXIT, REST_RATE, REST_OFFSET = 51, 52, 53, 54, 55, 56, 57
REST_BLOCK, REST_FLICKER = 58, 59  # flicker check: periods per block, readings outside that end a rest
# Quadratic drag Cq thd |thd| (docs/model.md section 3): in the laws' T_fr_hat [N m s^2/rad^2], and
# in the prediction as Cq / I_rod [1/rad] (0: none)
CQ_HAT, KF_CQ = 60, 61
NC = 62
# Half-widths of the rest zone in counts about the calibration's upright: the upright code, and
# two codes away (leave at once); the 1e-3 count margin only absorbs float rounding of (code - c0) q.
REST_HALF_COUNTS, REST_FAR_COUNTS = 0.5 + 1e-3, 1.5 + 1e-3

LAW_OFF = -1
LAW_CODES = {name: i for i, name in enumerate(CONTROLLERS)}
THDD_CODES = {name: i for i, name in enumerate(THDD_SOURCES)}
RATE_FD, RATE_KALMAN, RATE_KALMAN_MODEL = 0, 1, 2
RATE_CODES = {"fd": RATE_FD, "kalman": RATE_KALMAN, "kalman_model": RATE_KALMAN_MODEL}

# Controller state layout (persistent between periods).
S_INTEG, S_THM_PREV, S_THD_LP, S_THD_PREV, S_X0, S_X1, S_X2, S_W, S_REST, S_REST_N, S_FLICK, S_BLOCK = range(12)
NCS = 12


# The gain slots g0..g3 of each law: the one declaration of their order. The controller vector
# (GAIN0..GAIN3), the TRIAL command (firmware/PROTOCOL.md "Gains by law"), the Python firmware and
# the C firmware (through generated_params.h's GEN_GAIN_<LAW>_<NAME>, pipeline/rig/firmware_header.py)
# all read it. The names are the fields of control.<law> (the LQR's: its design, control/lqr.py).
GAIN_SLOTS: dict[str, tuple[str, ...]] = {"pd": ("kp", "kd"), "smc": ("eta", "gamma", "delta"),
                                          "pid": ("kp", "ki", "kd", "feedforward"),
                                          "lqr": ("k_theta", "k_theta_dot")}
N_GAIN_SLOTS = GAIN3 - GAIN0 + 1   # what a TRIAL carries, unused slots 0


def named_gains(params: Params, law: str) -> dict[str, float]:
    """The law's gains by name (the used slots of :func:`gains_of`)."""
    return dict(zip(GAIN_SLOTS[law], gains_of(params, law)))


def gains_of(params: Params, law: str) -> tuple[float, float, float, float]:
    """The four gain slots of ``law`` in :data:`GAIN_SLOTS` order (the protocol's TRIAL command)."""
    if law == "lqr":   # designed from control.lqr's weights on the linearisation of these params
        from pipeline.control.lqr import design

        used = tuple(design(params).gains)
    elif law in GAIN_SLOTS:
        section = getattr(params.control, law)
        used = tuple(float(getattr(section, name)) for name in GAIN_SLOTS[law])
    else:
        raise UserError(f"unknown controller {law!r}: choose one of {', '.join(CONTROLLERS)}")
    g0, g1, g2, g3 = used + (0.0,) * (N_GAIN_SLOTS - len(used))
    return g0, g1, g2, g3


def with_slot_gains(control: Control, law: str, slots: tuple[float, ...]) -> Control:
    """``control`` with ``law``'s gains read from its slots (the inverse of :func:`gains_of`).

    The schema checks them (a ``kp <= 0`` raises its ``ValueError``); a true/false gain
    (the PID's feed-forward) is true for any non-zero slot. The LQR's gains are its design's,
    not a section's: ``control`` comes back as it is and the caller sets the slots.
    """
    if law == "lqr":
        return control
    section = getattr(control, law)
    values = {name: (bool(v) if isinstance(getattr(section, name), bool) else v)
              for name, v in zip(GAIN_SLOTS[law], slots)}
    return dataclasses.replace(control, **{law: dataclasses.replace(section, **values)})


def effective_kd(params: Params, law: str) -> float:
    """Rate gain of the linearised law [N m s/rad]: what limits the sampling period."""
    c, i_eq = params.control, params.plant.I_eq
    if law == "pd":
        return c.pd.kd
    if law == "smc":
        return i_eq * (c.smc.gamma + c.smc.eta / c.smc.delta)
    return c.pid.kd


def rate_limit_message(params: Params, law: str) -> str | None:
    """A message if the controller period makes the sampled law unstable, else None.

    The fast pole of ``I_eq s^2 + kd s + kp`` is ``kd / I_eq``; its zero-order
    hold discretisation is stable only for ``Ts < 2 I_eq / kd`` (docs/model.md
    section 5: 3.5 ms, 285 Hz, for the paper's PD).
    """
    if law == "lqr":     # the exact test: the sampled law on the design model (docs/model.md section 12)
        from pipeline.control.lqr import design

        radius = design(params).radius_sampled
        if radius < 1.0:
            return None
        return (f"control.rate_hz = {params.control.rate_hz:g}: the sampled LQR is unstable (spectral radius "
                f"{radius:.4f} >= 1); raise the rate or lower control.lqr's q_theta / r")
    kd = effective_kd(params, law)
    if kd <= 0:
        return None
    ts_max = 2 * params.plant.I_eq / kd
    ts = params.control.period_s
    if ts >= ts_max:
        return (f"control.rate_hz = {params.control.rate_hz:g}: the sampled {law.upper()} is unstable "
                f"(period {ts * 1e3:.3g} ms >= 2 I_eq / kd = {ts_max * 1e3:.3g} ms); "
                f"raise the rate above {1 / ts_max:.0f} Hz or lower the rate gain")
    return None


class LoopGains(Protocol):
    """What the loop reads of a fixed-gain estimator (:class:`pipeline.estimate.gains.EstimatorGains`)."""

    F: Sequence[Sequence[float]]
    B: Sequence[float]
    K: Sequence[float]
    deadzone_rad: float
    law_uses_estimate: bool
    friction: Sequence[float]


def control_vector(params: Params, law: str | None, *, kalman: LoopGains | None = None) -> np.ndarray:
    """Pack the controller's parameters; ``law=None`` leaves the motors off (drop test).

    ``kalman`` supplies a fixed-gain estimator for ``control.estimator = kalman`` or
    ``kalman_model`` (:func:`pipeline.estimate.loop.fixed_gains`).
    """
    pl, fr, mo, se, co, sim = (params.plant, params.friction, params.motor, params.sensor,
                               params.control, params.sim)
    c = np.zeros(NC)
    c[LAW] = LAW_OFF if law is None else LAW_CODES[law]
    if law is not None:
        c[GAIN0:GAIN3 + 1] = gains_of(params, law)
    c[INTEG_MAX] = co.pid.integ_max
    c[G_HAT], c[IEQ_HAT], c[CV_HAT], c[CC_HAT], c[CQ_HAT] = pl.G, pl.I_eq, fr.Cv, fr.Cc, fr.Cq
    c[J1_HAT], c[J2_HAT] = pl.J1, pl.J2
    c[C1], c[C2] = pl.wheel_inertias(sim.model)
    c[RAKT1] = c[RAKT2] = mo.Ra / mo.Kt
    c[KV1_HAT] = c[KV2_HAT] = mo.Kv
    c[VLAW] = 1.0 if co.voltage_law == "full" else 0.0
    c[VMAX], c[PWM_MAX], c[PWM_Q] = mo.v_max, mo.pwm_max, float(mo.pwm_quantise)
    c[ALLOC], c[WEIGHT] = ALLOC_CODES[co.allocation], co.weight
    c[THDD_SRC] = THDD_CODES[co.thdd]
    c[SENSING] = 1.0 if sim.sensing == "adc" else 0.0
    c[RATE_SRC] = RATE_CODES[co.estimator]
    ts = co.period_s
    n_sub = ts / sim.dt
    if abs(n_sub - round(n_sub)) > 1e-9 * n_sub or round(n_sub) < 1:
        raise UserError(f"control.rate_hz = {co.rate_hz:g}: the control period {ts * 1e3:.6g} ms "
                        f"must be a whole number of sim.dt = {sim.dt * 1e3:g} ms steps")
    c[N_SUB], c[TS] = round(n_sub), ts
    c[LP_A] = co.fd_lowpass_a
    c[Q_CAL], c[C0_CAL] = se.rad_per_count, se.upright_counts
    rest = co.rest
    c[REST_ON] = 1.0 if rest.enabled and sim.sensing == "adc" else 0.0
    scale_rest_zone(c, rest, se.rad_per_count)
    c[REST_ENTER], c[REST_EXIT], c[REST_RATE] = rest.enter_periods, rest.exit_periods, rest.max_rate
    c[REST_BLOCK], c[REST_FLICKER] = rest.flicker_periods, rest.flicker_max
    if kalman is not None:
        c[KF_F:KF_F + 9] = np.asarray(kalman.F, float).ravel()
        c[KF_B:KF_B + 3] = np.asarray(kalman.B, float).ravel()
        c[KF_K:KF_K + 3] = np.asarray(kalman.K, float).ravel()
        c[KF_THETA] = float(bool(kalman.law_uses_estimate))
        c[KF_DZ] = float(kalman.deadzone_rad)
        c[KF_CV], c[KF_CC], c[KF_CQ] = (float(f) for f in kalman.friction)
    elif co.estimator != "fd" and sim.sensing == "adc":
        raise UserError(f"control.estimator = {co.estimator} needs the estimator's gains")
    return c


def scale_rest_zone(c: np.ndarray, rest: Rest, rad_per_count: float) -> None:
    """Set the rest zone's half-widths in ``c`` [rad] for a calibration of ``rad_per_count`` [rad/count].

    The upright code, two codes away and the law's largest offset from the code's centre, in
    counts (``REST_HALF_COUNTS``, ``REST_FAR_COUNTS``, ``rest.max_offset_counts``) times the
    calibration: the design model's, or the rig's in force (the firmware's ``ctrl_rest_scale``).
    """
    c[REST_HALF], c[REST_FAR] = REST_HALF_COUNTS * rad_per_count, REST_FAR_COUNTS * rad_per_count
    c[REST_OFFSET] = rest.max_offset_counts * rad_per_count


@kernel
def kf_predict(c: NDArray[np.float64], x0: float, x1: float, x2: float, w: float) -> tuple[float, float, float]:
    """Prediction of the fixed-gain estimator: ``F x + B w``, less friction if the slots hold it.

    With friction, the rod's acceleration is ``w + x2 - sgn(x1) ((Cv + Cq |x1|) |x1| + Cc) / I_rod``
    (paper eq. 8 plus the quadratic drag, docs/model.md section 3) with the stick zone of docs/model.md section 3: a rod at rest stays at
    rest while ``|w + x2| <= Cc / I_rod``, and a rate that would cross zero within the
    period stops there.
    """
    p0 = c[KF_F] * x0 + c[KF_F + 1] * x1 + c[KF_F + 2] * x2 + c[KF_B] * w
    p1 = c[KF_F + 3] * x0 + c[KF_F + 4] * x1 + c[KF_F + 5] * x2 + c[KF_B + 1] * w
    p2 = c[KF_F + 6] * x0 + c[KF_F + 7] * x1 + c[KF_F + 8] * x2 + c[KF_B + 2] * w
    cvr, ccr, cqr = c[KF_CV], c[KF_CC], c[KF_CQ]
    if cvr == 0.0 and ccr == 0.0 and cqr == 0.0:
        return p0, p1, p2
    ts = c[TS]
    net = w + x2
    if x1 == 0.0 and abs(net) <= ccr:
        return x0, 0.0, p2
    s = 1.0 if (x1 > 0.0 or (x1 == 0.0 and net > 0.0)) else -1.0
    a1 = abs(x1)
    fm = (cvr + cqr * a1) * a1 + ccr  # |friction| at x1 (cqr = 0: cvr |x1| + ccr, bit for bit)
    acc = net - s * fm
    x1n = x1 + acc * ts
    if x1n * s < 0.0 and abs(net) <= fm:
        t_stop = -x1 / acc
        return x0 + 0.5 * x1 * t_stop, 0.0, p2
    return x0 + x1 * ts + 0.5 * acc * ts * ts, x1n, p2


@kernel
def rest_update(cs: NDArray[np.float64], c: NDArray[np.float64], theta_adc: float, thd_hat: float,
                theta_law: float) -> bool:
    """Whether the motors rest this period (and the rest state for the next one).

    Rest starts after ``REST_ENTER`` periods with the ADC in the upright code
    (``|theta_adc| <= REST_HALF``) once ``|thd_hat| <= REST_RATE`` and the law's angle
    lies within ``REST_OFFSET`` of the code's centre (away from its edges); it ends
    after ``REST_EXIT`` periods outside it (hysteresis: a noisy code edge
    flickers for single samples), at once beyond ``REST_FAR``, or when
    ``REST_FLICKER`` readings of a block of ``REST_BLOCK`` periods fall outside
    the code (the rod rests so near an edge that the noise reads the next code:
    the law drives again to park it nearer the centre).
    """
    if c[REST_ON] == 0.0:
        return False
    inside = abs(theta_adc) <= c[REST_HALF]
    if cs[S_REST] != 0.0:
        if inside:
            cs[S_REST_N] = 0.0
        else:
            cs[S_REST_N] += 1.0
            cs[S_FLICK] += 1.0
            if cs[S_REST_N] >= c[REST_EXIT] or abs(theta_adc) > c[REST_FAR]:
                cs[S_REST] = 0.0
                cs[S_REST_N] = 0.0
        cs[S_BLOCK] += 1.0
        if cs[S_BLOCK] >= c[REST_BLOCK]:
            # the noise reads the next code this often: the rod rests near an edge, try again
            if c[REST_FLICKER] > 0.0 and cs[S_FLICK] >= c[REST_FLICKER]:
                cs[S_REST] = 0.0
                cs[S_REST_N] = 0.0
            cs[S_BLOCK] = 0.0
            cs[S_FLICK] = 0.0
    elif inside:
        cs[S_REST_N] = min(cs[S_REST_N] + 1.0, 255.0)  # the firmware's uint8_t counter
        if (cs[S_REST_N] >= c[REST_ENTER] and abs(thd_hat) <= c[REST_RATE]
                and abs(theta_law - theta_adc) <= c[REST_OFFSET]):
            cs[S_REST] = 1.0
            cs[S_REST_N] = 0.0
            cs[S_FLICK] = 0.0
            cs[S_BLOCK] = 0.0
    else:
        cs[S_REST_N] = 0.0
    rests: bool = cs[S_REST] != 0.0
    return rests


@kernel
def controller_reset(cs: NDArray[np.float64], theta_meas: float) -> None:
    """Start-of-trial state: rod held still at ``theta_meas``."""
    cs[:] = 0.0
    cs[S_THM_PREV] = theta_meas
    cs[S_X0] = theta_meas


@kernel
def controller_update(cs: NDArray[np.float64], c: NDArray[np.float64], theta_meas: float, thd_true: float,
                      thdd_true: float, ad: float, bd: float) -> tuple[float, ...]:
    """One control period.

    Parameters
    ----------
    cs : controller state (updated in place)
    c : controller vector
    theta_meas : measured angle [rad] (true angle with ideal sensing)
    thd_true, thdd_true : the plant's rate and acceleration, used with ideal sensing
    ad, bd : wheel speeds [rad/s], used only by the ``full`` voltage law

    Returns
    -------
    (v1, v2, pwm1, pwm2, d1, d2, sigma, thd_hat, thdd_hat, u)
    """
    ts = c[TS]
    # --- rate and acceleration estimates
    if c[SENSING] == 0.0:
        thd_hat = thd_true
        thdd_est = thdd_true
    elif c[RATE_SRC] == RATE_FD:
        fd = (theta_meas - cs[S_THM_PREV]) / ts
        cs[S_THD_LP] += c[LP_A] * (fd - cs[S_THD_LP])
        thd_hat = cs[S_THD_LP]
        thdd_est = (thd_hat - cs[S_THD_PREV]) / ts
    else:
        p0, p1, p2 = kf_predict(c, cs[S_X0], cs[S_X1], cs[S_X2], cs[S_W])
        r = theta_meas - p0
        dz = c[KF_DZ]
        if dz > 0.0:
            # the measured code says only that theta lies within +-dz of theta_meas: correct by
            # how far the prediction lies outside that cell, not by the distance to its centre
            r = r - dz if r > dz else (r + dz if r < -dz else 0.0)
        cs[S_X0] = p0 + c[KF_K] * r
        cs[S_X1] = p1 + c[KF_K + 1] * r
        cs[S_X2] = p2 + c[KF_K + 2] * r
        thd_hat = cs[S_X1]
        thdd_est = cs[S_X2]
    cs[S_THM_PREV] = theta_meas
    theta_adc = theta_meas
    if c[SENSING] != 0.0 and c[RATE_SRC] != RATE_FD and c[KF_THETA] != 0.0:
        theta_meas = cs[S_X0]  # the law sees the estimator's angle, finer than one ADC code
    cs[S_THD_PREV] = thd_hat
    resting = rest_update(cs, c, theta_adc, thd_hat, theta_meas)
    # --- law
    law = c[LAW]
    g_hat, i_eq, cv, cc, cq = c[G_HAT], c[IEQ_HAT], c[CV_HAT], c[CC_HAT], c[CQ_HAT]
    sigma = 0.0
    if law == 0.0:
        u = pd_law(theta_meas, thd_hat, c[GAIN0], c[GAIN1], g_hat, cv, cc, cq)
    elif law == 1.0:
        sigma = smc_sigma(theta_meas, thd_hat, c[GAIN1])
        u = smc_law(theta_meas, thd_hat, c[GAIN0], c[GAIN1], c[GAIN2], g_hat, i_eq, cv, cc, cq)
    elif law == 3.0:
        u = lqr_law(theta_meas, thd_hat, c[GAIN0], c[GAIN1])
    else:
        if not resting:  # a resting rod is where it should be: nothing to integrate
            cs[S_INTEG] = pid_integrate(cs[S_INTEG], theta_meas, ts, c[INTEG_MAX])
        u = pid_law(theta_meas, thd_hat, cs[S_INTEG], c[GAIN0], c[GAIN1], c[GAIN2], c[GAIN3], g_hat, cv, cc,
                    cq)
    fr_law = friction_hat(thd_hat, cv, cc, cq)
    thdd_model = (g_hat * math.sin(theta_meas) - fr_law - u) / i_eq
    c1, c2 = c[C1], c[C2]
    if c[RATE_SRC] == RATE_KALMAN_MODEL:
        # model-aided: x2 is the disturbance acceleration on the rod (inertia I_eq - c1 - c2), with
        # friction in it unless the prediction models friction (KF_CC > 0);
        # I_rod thdd = G sin - T_fr - u - (c1 + c2) thdd + I_rod x2 solved for thdd
        # (no algebraic loop: x2 comes from past samples)
        fr_hat = fr_law if c[KF_CC] > 0.0 else 0.0
        thdd_est = (g_hat * math.sin(theta_meas) - fr_hat - u + (i_eq - c1 - c2) * cs[S_X2]) / i_eq
    src = c[THDD_SRC]
    thdd_hat = thdd_model if src == 0.0 else (thdd_est if src == 1.0 else 0.0)
    # --- allocation, torques (paper eqs. 2-3), volts (eqs. 36-37), PWM
    add_d, bdd_d, d1, d2 = allocate(u, c1, c2, int(c[ALLOC]), c[WEIGHT])
    t1 = d1 * c[J1_HAT] * (thdd_hat + add_d)
    t2 = d2 * c[J2_HAT] * (thdd_hat + bdd_d)
    full = c[VLAW] != 0.0
    quant = c[PWM_Q] != 0.0
    pwm1, v1 = volts_to_pwm(d1 * torque_to_volts(t1, c[RAKT1], c[KV1_HAT], ad, full),
                            c[VMAX], c[PWM_MAX], quant)
    pwm2, v2 = volts_to_pwm(d2 * torque_to_volts(t2, c[RAKT2], c[KV2_HAT], bd, full),
                            c[VMAX], c[PWM_MAX], quant)
    if resting:  # friction holds the rod: motors at 0 V, and the estimator is told so
        pwm1, v1, pwm2, v2 = 0.0, 0.0, 0.0, 0.0
    # known input of the model-aided estimator for the next period: the rod's acceleration from
    # gravity and the torques the applied (clamped, quantised) volts command, eqs. 36-37 inverted
    # (pipeline/estimate/models.py known_acceleration), with the ADC's angle as the offline
    # filter has it; friction is added by kf_predict (or left to the disturbance state x2)
    ta1 = (v1 - (c[KV1_HAT] * ad if full else 0.0)) / c[RAKT1]
    ta2 = (v2 - (c[KV2_HAT] * bd if full else 0.0)) / c[RAKT2]
    cs[S_W] = (g_hat * math.sin(theta_adc) - c1 / c[J1_HAT] * ta1 - c2 / c[J2_HAT] * ta2) / (i_eq - c1 - c2)
    return v1, v2, pwm1, pwm2, d1, d2, sigma, thd_hat, thdd_hat, u
