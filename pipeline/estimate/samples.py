"""Angle recordings for the estimators: read, put on the sample grid, mark missing samples.

A recording of the one schema (:mod:`pipeline.recording`, read by its reader) gives
the time ``t_s`` and the measured angle: ``theta_meas_rad`` in a simulation's,
``theta_rad`` in a rig's (ingest: the potentiometer's angle). A raw capture's
``adc`` counts (the serial layout, beside ``t_s``) are converted with the
calibration the rig reported, from the capture's ``.meta.json`` sidecar, or without
one ``sensor.rad_per_count`` and ``sensor.upright_counts``. The model-aided filter
also needs the motor voltages, ``v_alpha_V``/``v_beta_V`` or the PWM counts
``pwm_alpha``/``pwm_beta`` (a capture's ``pwm1``/``pwm2``). The truth columns a
simulation writes (``theta_rad``, ``theta_dot_rad_s`` beside ``theta_meas_rad``)
are kept for scoring only, never fed to a filter.

Samples are placed on a regular grid at the estimator's period; a time with
no row (a frame lost on the serial link) or a NaN angle is *missing*: it gets
a grid slot marked unmeasured, and no value is invented for it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline import recording
from pipeline.errors import UserError
from pipeline.model.params import Params
from pipeline.model.sensor import quantise


@dataclass(frozen=True)
class Samples:
    """A recording's samples on the estimator's regular grid ``t = t0 + k ts``."""

    t: np.ndarray              # [s]
    theta_meas: np.ndarray     # measured angle [rad], NaN where missing
    measured: np.ndarray       # bool
    v_alpha: np.ndarray        # applied voltages [V] (zeros if not recorded)
    v_beta: np.ndarray
    ts: float                  # sample period [s]
    has_voltages: bool
    truth_theta: np.ndarray | None = None      # [rad] (simulations only)
    truth_theta_dot: np.ndarray | None = None  # [rad/s]
    source: dict = field(default_factory=dict)

    @property
    def n_missing(self) -> int:
        return int((~self.measured).sum())


def _rig_calibration(path: Path, rad_per_count: float, upright_counts: float) -> tuple[float, float]:
    """The calibration a capture's sidecar (``<name>.meta.json``) recorded from the rig's handshake,
    else the given one (``sensor:``)."""
    import json

    meta = path.with_name(path.name[:-len(".csv")] + ".meta.json") if path.name.endswith(".csv") else None
    if meta is None or not meta.exists():
        return rad_per_count, upright_counts
    try:
        cal = json.loads(meta.read_text())["calibration"]
        return float(cal["rad_per_count"]), float(cal["upright_counts"])
    except (TypeError, KeyError, ValueError, OSError) as exc:
        raise UserError(f"{meta}: no readable calibration (rad_per_count, upright_counts) in the "
                        f"capture's sidecar ({type(exc).__name__})") from None


def _grid_index(t: np.ndarray, ts: float, where: str) -> np.ndarray:
    """Grid slot of each time; times must rise and lie on the grid within a quarter period."""
    k = np.rint((t - t[0]) / ts)
    if np.any(np.abs((t - t[0]) - k * ts) > 0.25 * ts):
        bad = int(np.argmax(np.abs((t - t[0]) - k * ts) > 0.25 * ts))
        raise UserError(f"{where}: time {t[bad]:.6g} s is off the {ts * 1e3:g} ms sample grid")
    k = k.astype(np.int64)
    if np.any(np.diff(k) <= 0):
        bad = int(np.argmax(np.diff(k) <= 0)) + 1
        raise UserError(f"{where}: time {t[bad]:.6g} s does not increase (row {bad + 2})")
    return k


def _on_grid(k: np.ndarray, n: int, values: np.ndarray | None, fill: float) -> np.ndarray | None:
    if values is None:
        return None
    out = np.full(n, fill)
    out[k] = values
    return out


def from_arrays(t: np.ndarray, theta_meas: np.ndarray, *, ts: float, v_alpha=None, v_beta=None,
                truth_theta=None, truth_theta_dot=None, where: str = "recording",
                source: dict | None = None) -> Samples:
    """Put samples at times ``t`` [s] onto the grid of period ``ts`` [s]."""
    t = np.asarray(t, float)
    if t.size < 2:
        raise UserError(f"{where}: needs at least two samples")
    if not np.all(np.isfinite(t)):
        raise UserError(f"{where}: time column has empty or non-numeric values")
    k = _grid_index(t, ts, where)
    n = int(k[-1]) + 1
    z = _on_grid(k, n, np.asarray(theta_meas, float), np.nan)
    has_v = v_alpha is not None and v_beta is not None
    va = _on_grid(k, n, np.asarray(v_alpha, float), np.nan) if has_v else np.zeros(n)
    vb = _on_grid(k, n, np.asarray(v_beta, float), np.nan) if has_v else np.zeros(n)
    if has_v:
        # the voltage written at a lost frame is unknown: hold the last one written
        # (the firmware holds its PWM between periods); it is an input, not a measurement
        va, vb = (pd.Series(v).ffill().fillna(0.0).to_numpy() for v in (va, vb))
    return Samples(t=t[0] + np.arange(n) * ts, theta_meas=z, measured=np.isfinite(z),
                     v_alpha=va, v_beta=vb, ts=ts, has_voltages=has_v,
                     truth_theta=_on_grid(k, n, truth_theta, np.nan),
                     truth_theta_dot=_on_grid(k, n, truth_theta_dot, np.nan),
                     source=dict(source or {}))


def decimation(step_s: float, ts: float, where: str) -> int:
    """Rows per estimator sample when a recording is finer than the estimator's period."""
    ratio = ts / step_s
    m = round(ratio)
    if m < 1 or abs(ratio - m) > 1e-6 * ratio:
        raise UserError(f"{where}: sample step {step_s * 1e3:g} ms does not divide the estimator "
                        f"period {ts * 1e3:g} ms")
    return m


def from_simulation(result, params: Params, *, rate_hz: float | None = None,
                    drop_mask: np.ndarray | None = None) -> Samples:
    """A recording of a :class:`~pipeline.sim.runner.SimResult`, sampled at ``rate_hz``.

    The closed loop measures the angle every control period; a drop test
    measures it every ``dt`` and with ideal sensing not at all, so here the
    true angle is quantised with the sensor's calibration. ``drop_mask``
    (bool per kept sample) marks samples to treat as lost.
    """
    rate_hz = params.control.rate_hz if rate_hz is None else rate_hz
    ts = 1.0 / rate_hz
    m = decimation(params.sim.dt, ts, "simulation")
    sel = np.arange(0, result.t.size, m)
    if drop_mask is not None:
        sel = sel[~np.asarray(drop_mask, bool)]
    se = params.sensor
    if result.config.get("sensing") == "adc":
        z = result.theta_meas[sel]
    else:
        z = (quantise(result.theta[sel], se.rad_per_count, se.upright_counts) - se.upright_counts) \
            * se.rad_per_count
    t = result.t[sel]
    return from_arrays(t, z, ts=ts, v_alpha=result.v_alpha[sel], v_beta=result.v_beta[sel],
                       truth_theta=result.theta[sel], truth_theta_dot=result.theta_dot[sel],
                       where="simulation", source={"source": "simulation",
                                                   "controller": result.config.get("controller"),
                                                   "experiment": result.config.get("experiment")})


_V_COLS = (("v_alpha_V", "v_beta_V"), ("pwm_alpha", "pwm_beta"), ("pwm1", "pwm2"))


def _raw_capture(path: Path, params: Params) -> tuple[pd.DataFrame, np.ndarray, np.ndarray]:
    """A capture's counts (``adc``; ``pwm1``, ``pwm2``) -- the raw serial layout, not the recording
    schema -- as ``(frame, t [s], angle [rad])``, with the rig's own calibration from its sidecar
    if there."""
    try:
        df = pd.read_csv(path)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: not a readable CSV ({type(exc).__name__})") from None
    if "t_s" not in df.columns:
        raise UserError(f"{path}: no time column t_s")
    t = pd.to_numeric(df["t_s"], errors="coerce").to_numpy(float)
    if not np.all(np.isfinite(t)):
        bad = int(np.argmax(~np.isfinite(t)))
        raise UserError(f"{path} line {bad + 2}: column t_s is not a number")
    if np.any(np.diff(t) <= 0):
        bad = int(np.argmax(np.diff(t) <= 0)) + 1
        raise UserError(f"{path} line {bad + 2}: time {t[bad]:.6g} s does not increase")
    se = params.sensor
    rpc, up = _rig_calibration(path, se.rad_per_count, se.upright_counts)
    return df, t, (pd.to_numeric(df["adc"], errors="coerce").to_numpy(float) - up) * rpc


def _header(path: Path) -> list[str]:
    try:
        with open(path, newline="") as fh:
            return [c.strip() for c in fh.readline().strip().split(",")]
    except FileNotFoundError:
        raise UserError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: not a readable CSV ({type(exc).__name__})") from None


def read_csv(path: str | Path, params: Params, *, rate_hz: float | None = None) -> Samples:
    """Read a recording CSV (module docstring) onto the estimator's grid at ``rate_hz``."""
    path = Path(path)
    if "adc" in _header(path):            # a raw capture's counts
        df, t, z = _raw_capture(path, params)
    else:                                 # a recording of the schema, through its one reader
        rec = recording.read(path, ("t_s",))
        if "theta_meas_rad" in rec:       # a simulation: what the controller measured
            z = rec["theta_meas_rad"]
        elif "theta_rad" in rec:          # a rig's recording: its angle is the measured one
            z = rec["theta_rad"]
        else:
            raise UserError(f"{path}: no measured angle (expected a theta_meas_rad or theta_rad column, "
                            f"or a capture's adc)")
        df, t = rec.frame(), rec.t_s
    rate_hz = params.control.rate_hz if rate_hz is None else rate_hz
    ts = 1.0 / rate_hz
    if t.size >= 2:
        step = float(np.median(np.diff(t)))
        if step < 0.75 * ts:
            m = decimation(step, ts, str(path))
            k = np.rint((t - t[0]) / step).astype(np.int64)
            keep = k % m == 0
            df, t, z = df[keep], t[keep], z[keep]
    va = vb = None
    for a, b in _V_COLS:
        if a in df.columns and b in df.columns:
            va, vb = (pd.to_numeric(df[c], errors="coerce").to_numpy(float) for c in (a, b))
            if a.startswith("pwm"):
                va, vb = va * params.motor.v_max / params.motor.pwm_max, vb * params.motor.v_max / params.motor.pwm_max
            break
    truth = {}
    if "theta_meas_rad" in df.columns and "theta_rad" in df.columns and "theta_dot_rad_s" in df.columns:
        truth = {"truth_theta": df["theta_rad"].to_numpy(float),
                 "truth_theta_dot": df["theta_dot_rad_s"].to_numpy(float)}
    return from_arrays(t, z, ts=ts, v_alpha=va, v_beta=vb, where=str(path), **truth,
                       source={"file": str(path)})
