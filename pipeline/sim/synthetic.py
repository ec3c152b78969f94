"""Known-truth recordings from the simulator: drop tests and motor steps as a rig would give them.

Until the capture stage lands these stand in for the (virtual) rig, and the
tests use them to check that the fits recover parameters they were not told.
A drop is simulated with the project's plant (:func:`pipeline.sim.runner.drop`,
motors open-circuited) at ``sim.dt``, sampled at the recording rate after an
unaligned release instant, offset by a calibration error, and read through
the ADC (:func:`pipeline.model.sensor.quantise`) with seeded Gaussian noise.
A step integrates the clamped-rod wheel (:func:`pipeline.model.motor.wheel_accel`,
RK4) under a PWM-quantised voltage that reaches the wheel after a dead time.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.signal import lfilter

from pipeline import recording
from pipeline.atomic_files import write_json
from pipeline.model.motor import wheel_accel
from pipeline.model.params import Params
from pipeline.model.sensor import quantise
from pipeline.sim.runner import drop


def _hermite(t_grid: np.ndarray, x: np.ndarray, xd: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Cubic Hermite interpolation of ``x`` (rate ``xd``) on a uniform ``t_grid`` at ``t``."""
    dt = t_grid[1] - t_grid[0]
    k = np.clip(np.floor((t - t_grid[0]) / dt).astype(int), 0, t_grid.size - 2)
    s = (t - t_grid[k]) / dt
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * x[k] + (s3 - 2 * s2 + s) * dt * xd[k]
            + (3 * s2 - 2 * s3) * x[k + 1] + (s3 - s2) * dt * xd[k + 1])


def synth_drop(params: Params, *, theta0_deg: float = 90.0, duration_s: float = 30.0,
               wheels: str = "free", rate_hz: float = 500.0, t_release_s: float = 0.5,
               offset_rad: float = 0.0, quantised: bool = True, noise_counts: float | None = None,
               seed: int = 0, truth_dt: float = 1e-4, counts_per_rev: int | None = None,
               noise_corr_s: float = 0.0, start_s: float = 0.0, hand_s: float = 0.0,
               time_jitter: float = 0.0, angle_scale: float = 1.0, sensor_bend: float = 0.0,
               stall_at_s: float | None = None, stall_s: float = 0.0, push_deg_s: float = 0.0,
               ) -> tuple[pd.DataFrame, dict[str, Any]]:
    """A drop-test recording (columns ``t_s``, ``theta_rad``) and its sidecar metadata.

    Parameters
    ----------
    params : Params
        The truth: plant, friction and sensor (``pot_turns``, ``adc_bits``, ``upright_counts``).
    theta0_deg : release angle from upright [deg]
    duration_s : recording length [s], from ``t = 0``; the release is at ``t_release_s``
    wheels : ``free`` or ``locked`` (docs/model.md section 3)
    offset_rad : calibration error of the recorded angle (recorded minus true) [rad]
    quantised : read through the ADC; ``False`` records the true angle plus noise
    noise_counts : Gaussian noise before quantisation [counts, 1 sigma]; default ``sensor.noise_counts``
    seed : noise generator seed
    truth_dt : the simulator's RK4 step for the truth [s]; finer than the fit's 1 ms so
        that the recording is not made of the model's own discretisation
    counts_per_rev : read through an incremental encoder of this many counts per revolution
        (zeroed hanging) instead of the potentiometer's ADC
    noise_corr_s : correlation time of the noise [s] (first-order, AR(1)); 0 = white
    start_s : the log starts this long after ``t = 0`` (``start_s > t_release_s``: mid-swing)
    hand_s : before the release a hand carries the rod for this long from 20 deg short of
        ``theta0_deg`` to it, arriving at rest (a hand-held start); 0 = held still
    time_jitter : irregular sampling: each time stamp moves by up to this fraction of the period

    The faults a real rig's log has (each 0 / None: absent):

    angle_scale : the sensor reads this many times the angle about hanging (a wrong counts-per-degree)
    sensor_bend : a non-linear sensor: the reading about hanging is ``dev + sensor_bend dev^2``
        [1/rad], bent on one side of rest and not the other (a magnetic sensor off its axis)
    stall_at_s, stall_s : the logger pauses at ``stall_at_s`` for ``stall_s`` while its time stamps come
        from a sample count: that stretch is lost and every later stamp is ``stall_s`` early
    push_deg_s : the hand that lets go pushes: the rod leaves the release angle at this rate [deg/s]
    """
    truth = params.replace(sim=dataclasses.replace(params.sim, dt=truth_dt))
    sim = drop(truth, theta0_deg, duration=duration_s - t_release_s + 2 * truth_dt + stall_s, wheels=wheels,
               thd0=math.radians(push_deg_s))
    rng = np.random.default_rng(seed)
    t = np.arange(round(duration_s * rate_hz) + 1) / rate_hz
    if time_jitter > 0:
        t = t + time_jitter / rate_hz * rng.uniform(-1.0, 1.0, t.size)
        t[0] = 0.0
    t = t[t >= start_s]
    t_true = t if stall_at_s is None else np.where(t >= stall_at_s, t + stall_s, t)
    tau = t_true - t_release_s
    theta = np.where(tau <= 0, sim.theta[0], _hermite(sim.t, sim.theta, sim.theta_dot, np.maximum(tau, 0)))
    if hand_s > 0:
        # A smooth carry (cosine blend) that ends at rest at the release angle.
        s_hand = np.clip((tau + hand_s) / hand_s, 0.0, 1.0)
        carry = math.radians(20.0) * (1.0 - 0.5 * (1.0 - np.cos(math.pi * s_hand)))
        theta = np.where(tau <= 0, sim.theta[0] + np.sign(math.pi - sim.theta[0]) * carry, theta)
    se = params.sensor
    q = se.rad_per_count if counts_per_rev is None else 2 * math.pi / counts_per_rev
    noise = se.noise_counts if noise_counts is None else noise_counts
    white = rng.standard_normal(t.size)
    if noise_corr_s > 0:
        # AR(1) with unit variance and correlation exp(-dt / noise_corr_s) between samples.
        phi = math.exp(-1.0 / (rate_hz * noise_corr_s))
        white = lfilter([math.sqrt(1 - phi**2)], [1.0, -phi], white)
        white[0] = rng.standard_normal()
    jitter = noise * q * white
    if angle_scale != 1.0 or sensor_bend != 0.0:
        hang0 = math.pi * (2 * round((theta[-1] - math.pi) / (2 * math.pi)) + 1)
        dev = theta - hang0
        theta = hang0 + angle_scale * dev + sensor_bend * dev * dev
    if counts_per_rev is not None:
        hang = math.pi * (2 * round((theta[0] - math.pi) / (2 * math.pi)) + 1)
        counts = np.floor((theta + jitter - hang) / q + 0.5)
        recorded = hang + counts * q + offset_rad
    elif quantised:
        codes = quantise(theta + jitter, q, se.upright_counts)
        recorded = (codes - se.upright_counts) * q + offset_rad
    else:
        recorded = theta + jitter + offset_rad
    meta = {
        "source": "virtual rig (simulation)", "experiment": "drop", "wheels": wheels,
        "model": params.sim.model, "rate_hz": rate_hz, "seed": seed,
        "theta0_deg": theta0_deg, "t_release_s": t_release_s, "offset_rad": offset_rad,
        "noise_counts": noise, "truth_dt": truth_dt,
        "counts_per_rev": counts_per_rev, "noise_corr_s": noise_corr_s, "start_s": start_s,
        "hand_s": hand_s, "time_jitter": time_jitter,
        "faults": {"angle_scale": angle_scale, "sensor_bend": sensor_bend, "stall_at_s": stall_at_s,
                   "stall_s": stall_s, "push_deg_s": push_deg_s},
        "truth": {"Cv": params.friction.Cv, "Cc": params.friction.Cc, "Cq": params.friction.Cq,
                  "G": params.plant.G,
                  "I": params.plant.I_eq if wheels == "locked" else params.plant.I_arm,
                  # Free wheels turn against the rod through their bearings' drag b (docs/model.md
                  # section 3): the rod feels about 2 b more viscous friction (wheel time constants
                  # J/b of 10-20 s are far slower than the swing).
                  "Cv_apparent": params.friction.Cv + (2 * params.motor.b if wheels == "free" else 0.0)},
    }
    if counts_per_rev is not None:
        meta.update(counts_per_rev=counts_per_rev, rad_per_count=q)
    elif quantised:
        meta.update(adc_bits=se.adc_bits, pot_turns=se.pot_turns, rad_per_count=q)
    return pd.DataFrame({"t_s": t, "theta_rad": recorded}), meta


def synth_step(params: Params, *, wheel: int = 2, volts: float = 6.0, t_step_s: float = 1.0,
               dead_time_s: float = 0.02, duration_s: float = 30.0, rate_hz: float = 100.0,
               noise_rad_s: float = 0.0, seed: int = 0, dt: float = 1e-3) -> tuple[pd.DataFrame, dict[str, Any]]:
    """A clamped-rod motor step (columns ``t_s``, ``voltage_V``, ``omega_rad_s``) and its sidecar.

    The commanded voltage is rounded to a whole PWM count (``motor.pwm_max``)
    and reaches the wheel ``dead_time_s`` after it is recorded; the wheel's
    inertia is ``J1`` or ``J2`` by ``wheel``; ``noise_rad_s`` is the speed
    sensor's white noise [rad/s, 1 sigma].
    """
    mo = params.motor
    J = params.plant.J1 if wheel == 1 else params.plant.J2
    v_cmd = mo.v_max * round(volts / mo.v_max * mo.pwm_max) / mo.pwm_max
    n = round(duration_s / dt)
    w = np.zeros(n + 1)
    for k in range(n):
        def volt_at(tt: float) -> float:
            return v_cmd if tt >= t_step_s + dead_time_s else 0.0

        tk = k * dt

        def f(ww: float, tt: float) -> float:
            return wheel_accel(ww, volt_at(tt), J, mo.Kt, mo.Kv, mo.Ra, mo.b)

        k1 = f(w[k], tk)
        k2 = f(w[k] + 0.5 * dt * k1, tk + 0.5 * dt)
        k3 = f(w[k] + 0.5 * dt * k2, tk + 0.5 * dt)
        k4 = f(w[k] + dt * k3, tk + dt)
        w[k + 1] = w[k] + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    t_grid = np.arange(n + 1) * dt
    t = np.arange(round(duration_s * rate_hz) + 1) / rate_hz
    omega = np.interp(t, t_grid, w)
    rng = np.random.default_rng(seed)
    omega = omega + noise_rad_s * rng.standard_normal(t.size)
    voltage = np.where(t >= t_step_s, v_cmd, 0.0)
    damping = mo.Kt * mo.Kv / mo.Ra + mo.b
    meta = {
        "source": "virtual rig (simulation)", "experiment": "motor step", "wheel": wheel,
        "rate_hz": rate_hz, "seed": seed, "noise_rad_s": noise_rad_s, "t_step_s": t_step_s,
        "truth": {"K": (mo.Kt / mo.Ra) / damping, "tau": J / damping, "dead_time": dead_time_s,
                  "Kt": mo.Kt, "Kv": mo.Kv, "Ra": mo.Ra, "b": mo.b, "J": J},
    }
    return pd.DataFrame({"t_s": t, "voltage_V": voltage, "omega_rad_s": omega}), meta


def write_synth_recordings(truth: Params, plan: Any, out_dir: Path) -> list[Path]:
    """``drop_<i>.csv`` and ``step_<i>.csv`` with sidecars, simulated from ``truth``.

    ``truth`` is the hidden true rig (:meth:`pipeline.model.params.Params.truth`, from
    ``virtual_rig.truth``); ``plan`` the ``synth`` section (:class:`pipeline.model.params.Synth`),
    whose drops' pot and ADC noise are the recordings' sensor; each drop is
    released a little later than the last (13.7 ms), off the sample grid.
    """
    truth = truth.replace(
        sensor=dataclasses.replace(truth.sensor, pot_turns=plan.drops.pot_turns,
                                   noise_counts=plan.drops.noise_counts))
    d, s = plan.drops, plan.steps
    written = []
    for i, th0 in enumerate(d.theta0_deg, start=1):
        frame, meta = synth_drop(truth, theta0_deg=float(th0), duration_s=d.duration_s, wheels=d.wheels,
                                 rate_hz=d.rate_hz, t_release_s=d.t_release_s + 0.0137 * i,
                                 offset_rad=math.radians(d.offset_deg), seed=plan.seed * 1000 + i)
        written.append(_write(out_dir / f"drop_{i}.csv", frame, meta))
    for i, volts in enumerate(s.volts, start=1):
        frame, meta = synth_step(truth, wheel=s.wheel, volts=float(volts), t_step_s=s.t_step_s,
                                 dead_time_s=s.dead_time_s, duration_s=s.duration_s, rate_hz=s.rate_hz,
                                 noise_rad_s=s.noise_rad_s, seed=plan.seed * 1000 + 100 + i)
        written.append(_write(out_dir / f"step_{i}.csv", frame, meta))
    return written


def _write(path: Path, frame: pd.DataFrame, meta: dict[str, Any]) -> Path:
    recording.write(path, frame, float_format="%.9g")
    write_json(path.with_name(path.stem + ".meta.json"), meta, exact=True)   # the truth, every bit
    return path
