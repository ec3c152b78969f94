"""The compiled closed loop: RK4 plant at ``dt``, controller every ``N_SUB`` steps.

One compiled function, :func:`run_rows`, integrates trajectories and accumulates their
metrics; :func:`run` runs one, :func:`run_batch` many in parallel (one thread per core, each
taking the next chunk of rows; :func:`run_rows` releases the GIL). The
single-trajectory API records every step, the batch records nothing, and both
go through the same code: one path for the physics. Each row's result depends on
its row only (the sensor noise is seeded per row), never on the thread schedule.

From the recovery time ``T_REC`` on (what the hardware feels once the rod is up):
direction-relay switches per second (sign changes of the PWM, a 0 leaves a relay
where it is, both motors summed), the RMS of ``sqrt((V1^2 + V2^2) / 2)`` and the
share of control periods whose measured angle is the upright code; all NaN if
the rod fell or the run ends before ``T_REC``. ``iae_2s``: IAE over the first 2 s.

Metrics (docs/model.md section 8; the definitions are :mod:`pipeline.sim.metrics`'s, which
scores a recorded run, and a test holds the two equal) use the true angle, in degrees and seconds:
IAE and ITAE by the trapezoid rule on the ``dt`` grid, RMS of the applied
(piecewise-constant) voltages, settling time (the first instant after which
``|e|`` stays inside the band; NaN if it never does), overshoot beyond zero
opposite the initial angle, final error, peak wheel speed, whether and when
the rod fell over, and the fraction of control periods with a motor at the
voltage limit.
"""

from __future__ import annotations

import itertools
import math
import os
import threading

import numpy as np
from numba import njit

from pipeline._jitcache import kernel
# run() compiles controller_update and the plant into itself; numba's cache folder is keyed on
# every compiled source (pipeline/_jitcache.py), so an edit to control or model recompiles it.
from pipeline.control.controller import (C0_CAL, LAW, N_SUB, NCS, Q_CAL, REST_HALF, SENSING, VMAX,
                                         controller_reset, controller_update)
from pipeline.model.plant import step, theta_ddot
from pipeline.model.sensor import adc_code
from pipeline.sim.metrics import RECOVERY_IAE_S

# Run-settings vector layout.
DT, N_STEPS, THETA0, THD0, BAND, FALL, SEED, T_REC = range(8)
NS = 8

# Metrics vector layout.
IAE, ITAE, RMS_V1, RMS_V2, SETTLE, OVERSHOOT, FINAL_ERR, PEAK_WHEEL, FELL, T_FALL, SAT_FRAC, MAX_ABS = range(12)
RELAY_SW, RMS_V_REC, UPRIGHT_FRAC, IAE_2S = 12, 13, 14, 15
NM = 16
METRIC_NAMES = ("iae", "itae", "rms_v_alpha", "rms_v_beta", "settle_time", "overshoot_deg",
                "final_error_deg", "peak_wheel_speed", "fell", "t_fall", "sat_frac", "max_abs_theta_deg",
                "relay_switches_per_s", "rms_v_after_recovery", "upright_code_frac", "iae_2s")

# Recorded channels (rows of the record; one column per step).
R_THETA, R_THD, R_AD, R_BD, R_V1, R_V2, R_PWM1, R_PWM2, R_SIGMA, R_THM, R_THDH, R_THDDH, R_U = range(13)
NR = 13
RECORD_NAMES = ("theta", "theta_dot", "alpha_dot", "beta_dot", "v_alpha", "v_beta", "pwm_alpha",
                "pwm_beta", "sigma", "theta_meas", "theta_dot_hat", "theta_ddot_hat", "u")

RAD2DEG = 180.0 / math.pi


@kernel
def _measure(theta, p, c, state, sensing):
    if sensing == 0.0:
        return theta
    return (adc_code(theta, p, state) - c[C0_CAL]) * c[Q_CAL]


# Not a kernel: it allocates its state. Without the GIL, so run_batch's threads run side by side.
# One compiled function for a single run and a batch's rows: numba optimises a function again
# inside every compiled caller, and this loop is what costs seconds to compile.
@njit(cache=True, error_model="numpy", nogil=True)
def run_rows(P, C, S, M, N_VALID, rec, record, lo, hi):
    """Integrate the closed-loop trajectories of rows ``lo`` to ``hi - 1``.

    Parameters
    ----------
    P, C, S : plant, controller and run-settings vectors, one row per run
    M : float array (rows, NM), gets each run's metrics
    N_VALID : int array (rows,), gets each run's number of recorded steps (fewer than
        ``n_steps + 1`` if the rod fell)
    rec : float array (NR, n_steps + 1), one row per channel (``RECORD_NAMES``), filled when
        ``record`` is true (a row is one contiguous series: no copy to take it out); with
        several runs, the last one's
    record : bool

    Notes
    -----
    Kept as one function: it is the simulator's compiled inner loop (sub-steps, the sensor, the
    control period, the metrics), and every call out of it is a call numba must inline or pay for
    at 5 kHz; `benchmarks/bench_sim_vs_c.py` holds it to a plain C loop's speed.
    """
    state = np.zeros(1, dtype=np.uint64)
    x = np.zeros(4)
    cs = np.zeros(NCS)
    for i in range(lo, hi):
        p, c, s = P[i], C[i], S[i]
        dt = s[DT]
        n = int(s[N_STEPS])
        if record and (rec.shape[0] != NR or rec.shape[1] < n + 1):
            raise ValueError("rec must be (NR, n_steps + 1)")   # the loop writes it unchecked
        n_sub = int(c[N_SUB])
        sensing = c[SENSING]
        band, fall = s[BAND], s[FALL]
        state[0] = np.uint64(int(s[SEED]))
        x[:] = 0.0
        x[0], x[1] = s[THETA0], s[THD0]
        m = M[i]
        m[:] = 0.0
        law_on = c[LAW] >= 0.0
        v1 = v2 = pwm1 = pwm2 = 0.0
        d1 = d2 = 0.0
        sigma = thd_hat = thdd_hat = u = 0.0
        sign0 = 1.0 if x[0] > 0.0 else (-1.0 if x[0] < 0.0 else 0.0)
        thm = _measure(x[0], p, c, state, sensing)
        controller_reset(cs, thm)
        last_out = -1
        e_prev = abs(x[0]) * RAD2DEG
        n_ctrl = 0
        n_sat = 0
        overshoot = 0.0
        peak_w = 0.0
        max_abs = e_prev
        n_valid = n + 1
        k_rec = int(math.ceil(s[T_REC] / dt - 1e-9))
        k_2s = int(round(RECOVERY_IAE_S / dt))
        relay1 = relay2 = 0.0  # direction relays, 1: negative (both start positive, as at reset)
        n_switch = 0
        n_rec = 0
        n_up = 0
        k_ctrl = 0  # the next control instant (k % n_sub == 0)
        iae = itae = iae_2s = sum_v1 = sum_v2 = sum_v_rec = 0.0  # sums in registers, not in m
        for k in range(n + 1):
            th = x[0]
            e = abs(th) * RAD2DEG
            if e > band * RAD2DEG:
                last_out = k
            ov = -sign0 * th * RAD2DEG if sign0 != 0.0 else e
            if ov > overshoot:
                overshoot = ov
            if e > max_abs:
                max_abs = e
            w = max(abs(x[2]), abs(x[3]))
            if w > peak_w:
                peak_w = w
            if k > 0:
                t = k * dt
                iae += 0.5 * (e_prev + e) * dt
                itae += 0.5 * ((t - dt) * e_prev + t * e) * dt
                if k <= k_2s:
                    iae_2s += 0.5 * (e_prev + e) * dt
            e_prev = e
            if abs(th) > fall:
                m[FELL] = 1.0
                m[T_FALL] = k * dt
                n_valid = k + 1
                if record:
                    _record(rec, k, x, v1, v2, pwm1, pwm2, sigma, thm, thd_hat, thdd_hat, u)
                break
            if law_on and k == k_ctrl and k < n:
                k_ctrl += n_sub
                thm = _measure(th, p, c, state, sensing) if k > 0 else thm
                thdd_true = theta_ddot(x, v1, v2, d1, d2, p)
                v1, v2, pwm1, pwm2, d1, d2, sigma, thd_hat, thdd_hat, u = controller_update(
                    cs, c, thm, x[1], thdd_true, x[2], x[3])
                n_ctrl += 1
                if abs(v1) >= c[VMAX] or abs(v2) >= c[VMAX]:
                    n_sat += 1
                r1 = 0.0 if pwm1 > 0.0 else (1.0 if pwm1 < 0.0 else relay1)
                r2 = 0.0 if pwm2 > 0.0 else (1.0 if pwm2 < 0.0 else relay2)
                if k >= k_rec:
                    n_switch += int(r1 != relay1) + int(r2 != relay2)
                    n_rec += 1
                    if abs(thm) <= c[REST_HALF]:
                        n_up += 1
                relay1, relay2 = r1, r2
            elif not law_on and sensing != 0.0:
                thm = _measure(th, p, c, state, sensing)
            elif not law_on:
                thm = th
            if record:
                _record(rec, k, x, v1, v2, pwm1, pwm2, sigma, thm, thd_hat, thdd_hat, u)
            if k == n:
                break
            sum_v1 += v1 * v1 * dt
            sum_v2 += v2 * v2 * dt
            if k >= k_rec:
                sum_v_rec += 0.5 * (v1 * v1 + v2 * v2) * dt
            step(x, v1, v2, d1, d2, p, dt)
        m[IAE], m[ITAE], m[IAE_2S] = iae, itae, iae_2s
        m[RMS_V1], m[RMS_V2], m[RMS_V_REC] = sum_v1, sum_v2, sum_v_rec
        t_end = (n_valid - 1) * dt
        if t_end > 0:
            m[RMS_V1] = math.sqrt(m[RMS_V1] / t_end)
            m[RMS_V2] = math.sqrt(m[RMS_V2] / t_end)
        span_rec = (n - k_rec) * dt
        if m[FELL] != 0.0 or span_rec <= 0.0 or n_rec == 0:
            m[RELAY_SW] = m[RMS_V_REC] = m[UPRIGHT_FRAC] = math.nan
        else:
            m[RELAY_SW] = n_switch / span_rec
            m[RMS_V_REC] = math.sqrt(m[RMS_V_REC] / span_rec)
            m[UPRIGHT_FRAC] = n_up / n_rec
        if m[FELL] != 0.0 or last_out == n:
            m[SETTLE] = math.nan
        else:
            m[SETTLE] = (last_out + 1) * dt
        m[OVERSHOOT] = overshoot
        m[FINAL_ERR] = x[0] * RAD2DEG
        m[PEAK_WHEEL] = peak_w
        m[SAT_FRAC] = n_sat / n_ctrl if n_ctrl > 0 else 0.0
        m[MAX_ABS] = max_abs
        if m[FELL] == 0.0:
            m[T_FALL] = math.nan
        N_VALID[i] = n_valid


def run(p, c, s, rec, record):
    """Integrate one closed-loop trajectory (:func:`run_rows` on one row).

    Parameters
    ----------
    p, c, s : plant, controller and run-settings vectors
    rec : float array (NR, n_steps + 1), filled when ``record`` is true
    record : bool

    Returns
    -------
    metrics : float array (NM,)
    n_valid : number of recorded steps (fewer than ``n_steps + 1`` if the rod fell)
    """
    M = np.empty((1, NM))
    n_valid = np.empty(1, dtype=np.int64)
    run_rows(_row(p), _row(c), _row(s), M, n_valid, rec, record, 0, 1)
    return M[0], int(n_valid[0])


def _row(v):
    return np.ascontiguousarray(v, dtype=np.float64).reshape(1, -1)


@kernel
def _record(rec, k, x, v1, v2, pwm1, pwm2, sigma, thm, thd_hat, thdd_hat, u):
    rec[0, k] = x[0]
    rec[1, k] = x[1]
    rec[2, k] = x[2]
    rec[3, k] = x[3]
    rec[4, k] = v1
    rec[5, k] = v2
    rec[6, k] = pwm1
    rec[7, k] = pwm2
    rec[8, k] = sigma
    rec[9, k] = thm
    rec[10, k] = thd_hat
    rec[11, k] = thdd_hat
    rec[12, k] = u


# Below this many steps in all (about 10 ms on one core) a batch runs in the calling thread:
# starting threads and handing them the GIL would cost more than they save.
MIN_THREADED_STEPS = 100_000


def batch_threads() -> int:
    """Threads of :func:`run_batch`: ``NUMBA_NUM_THREADS`` if set, else the cores this process may use."""
    env = os.environ.get("NUMBA_NUM_THREADS", "").strip()
    if env:
        return max(1, int(env))
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def run_batch(P, C, S, threads=None):
    """Metrics of many trajectories: row ``i`` of ``P``, ``C``, ``S`` is one run.

    ``P``, ``C``, ``S`` are C-contiguous float arrays with one row per run. Up to ``threads``
    (default :func:`batch_threads`) threads each take the next chunk of rows until none is
    left (four chunks per thread: trajectories of unequal length, a rod that falls ends early,
    keep every core busy; the GIL changes hands once per chunk, not per row); a batch of fewer
    than ``MIN_THREADED_STEPS`` steps runs in the calling thread. An exception in the caller
    (Ctrl-C) or a worker stops the others after their current chunk.
    """
    n = P.shape[0]
    out = np.empty((n, NM))
    n_valid = np.empty(n, dtype=np.int64)
    dummy = np.empty((NR, 1))   # never written: record is false
    n_threads = max(1, min(n, threads or batch_threads()))
    if n_threads == 1 or S[:, N_STEPS].sum() < MIN_THREADED_STEPS:
        run_rows(P, C, S, out, n_valid, dummy, False, 0, n)
        return out
    chunk = max(1, -(-n // (4 * n_threads)))
    starts = itertools.count(0, chunk)   # next() on a count is atomic under the GIL
    stop = threading.Event()
    errors = []

    def work():
        try:
            for lo in starts:
                if lo >= n or stop.is_set():
                    return
                run_rows(P, C, S, out, n_valid, dummy, False, lo, min(lo + chunk, n))
        except BaseException as exc:  # re-raised in the caller
            errors.append(exc)
            stop.set()

    workers = [threading.Thread(target=work, daemon=True) for _ in range(n_threads - 1)]
    for w in workers:
        w.start()
    try:
        work()   # the calling thread is one of the workers
    finally:
        stop.set()   # rows left (Ctrl-C here): the others stop after their current chunk
        for w in workers:
            w.join()
    if errors:
        raise errors[0]
    return out
