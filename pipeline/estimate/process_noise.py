"""Process-noise intensities from data: maximum likelihood on the innovations.

The measurement noise is fixed by the ADC (``q^2/12`` plus any measured
noise); the process-noise intensities are the free parameters, chosen to
maximise the innovation log-likelihood summed over one or more recordings.

Rule for the quantisation: at
rest, or creeping inside one ADC code, the quantisation error is a constant,
not white noise of variance ``q^2/12``, and a run of identical codes would
reward ever smaller process noise. So the likelihood is summed only over
samples where the code changes within ``window_s`` (default 0.2 s) centred on
the sample, the *moving* samples; the filter still runs over every sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import scipy.optimize

from pipeline.errors import UserError
from pipeline.estimate import kalman, models
from pipeline.estimate.samples import Samples
from pipeline.model.params import Params

# search boxes in log10 of the intensities [rad^2/s^5, rad^2/s^3]
_BOX = {"jerk_psd": (-2.0, 9.0), "bias_psd": (-8.0, 7.0), "accel_psd": (-8.0, 3.0)}


@dataclass(frozen=True)
class TuneResult:
    """Maximum-likelihood intensities for one estimator model."""

    kind: str                   # kinematic | model
    values: dict[str, float]    # jerk_psd, or bias_psd and accel_psd
    log_likelihood: float       # at the optimum, summed over recordings
    n_scored: int               # samples in the likelihood
    n_samples: int
    rule: str = ("maximum likelihood of the innovations over the moving samples "
                 "(the ADC code changes within the window)")
    window_s: float = 0.2
    per_recording: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"kind": self.kind, **self.values, "log_likelihood": self.log_likelihood,
                "n_scored": self.n_scored, "n_samples": self.n_samples, "rule": self.rule,
                "window_s": self.window_s, "recordings": self.per_recording}


def moving_mask(rec: Samples, window_s: float = 0.2) -> np.ndarray:
    """True where the measured code changes within ``window_s`` centred on the sample."""
    n = max(1, int(round(window_s / rec.ts)) | 1)
    z = pd.Series(rec.theta_meas)
    hi = z.rolling(n, center=True, min_periods=1).max().to_numpy()
    lo = z.rolling(n, center=True, min_periods=1).min().to_numpy()
    return rec.measured & (hi > lo)


def model_for(kind: str, ts: float, r: float, logs: np.ndarray,
              friction: tuple[float, ...] = (0.0, 0.0)) -> models.StateSpace:
    """The model of ``kind`` at log10 intensities ``logs``."""
    if kind == "kinematic":
        return models.kinematic(ts, 10.0 ** logs[0], r)
    return models.model_aided(ts, 10.0 ** logs[0], 10.0 ** logs[1], r, friction)


def known_input(rec: Samples, params: Params, kind: str) -> np.ndarray | None:
    """The model-aided filter's input for ``rec`` (None for the kinematic filter)."""
    if kind == "kinematic":
        return None
    # gravity at a lost sample: the last angle measured (an input, not a measurement)
    z = pd.Series(np.where(rec.measured, rec.theta_meas, np.nan)).ffill().fillna(0.0).to_numpy()
    return models.known_acceleration(params, z, rec.v_alpha, rec.v_beta)


def tune(recordings: list[Samples], params: Params, kind: str, *,
         window_s: float = 0.2) -> TuneResult:
    """Maximise the summed innovation log-likelihood over the intensities of ``kind``.

    Parameters
    ----------
    recordings : recordings on a common sample period
    params : Params
        Sensor (measurement noise) and, for the model-aided filter, plant and motor.
    kind : {"kinematic", "model"}
    """
    if kind not in models.KINDS:
        raise UserError(f"estimator model {kind!r}: must be one of {', '.join(models.KINDS)}")
    if not recordings:
        raise UserError("tuning needs at least one recording")
    ts = recordings[0].ts
    if any(abs(r.ts - ts) > 1e-12 for r in recordings):
        raise UserError("tuning recordings must share one sample period")
    if kind == "model" and not all(r.has_voltages for r in recordings):
        raise UserError("the model-aided filter needs the motor voltages (or PWM) in every recording")
    r_var = models.measurement_variance(params)
    fr = (0.0, 0.0)  # friction is left to the disturbance state, as in the loop
    data = [(rec.theta_meas, rec.measured, known_input(rec, params, kind), moving_mask(rec, window_s))
            for rec in recordings]
    n_scored = int(sum(d[3].sum() for d in data))
    if n_scored < 10:
        raise UserError(f"only {n_scored} moving samples: the recordings hold too little motion to tune on")
    names = ("jerk_psd",) if kind == "kinematic" else ("bias_psd", "accel_psd")
    box = np.array([_BOX[n] for n in names])

    def nll(logs: np.ndarray) -> float:
        logs = np.clip(logs, box[:, 0], box[:, 1])
        m = model_for(kind, ts, r_var, logs, fr)
        return -sum(kalman.log_likelihood(m, z, measured=meas, w=w, scored=sc) for z, meas, w, sc in data)

    # coarse grid (one decade), then Nelder-Mead in log10 from the best point
    axes = [np.arange(lo, hi + 0.5, 1.0) for lo, hi in box]
    grid = np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(names), -1).T
    start = min(grid, key=nll)
    opt = scipy.optimize.minimize(nll, start, method="Nelder-Mead",
                                  options={"xatol": 0.01, "fatol": 0.01, "maxiter": 400})
    logs = np.clip(opt.x, box[:, 0], box[:, 1])
    values = {n: float(10.0 ** v) for n, v in zip(names, logs)}
    m = model_for(kind, ts, r_var, logs, fr)
    per = [{**rec.source, "n_samples": int(rec.t.size), "n_missing": rec.n_missing,
            "n_scored": int(sc.sum()),
            "log_likelihood": kalman.log_likelihood(m, z, measured=meas, w=w, scored=sc)}
           for rec, (z, meas, w, sc) in zip(recordings, data)]
    return TuneResult(kind=kind, values=values, log_likelihood=float(-opt.fun), n_scored=n_scored,
                      n_samples=int(sum(r.t.size for r in recordings)), window_s=window_s,
                      per_recording=per)


def at_bound(result: TuneResult) -> list[str]:
    """Names of intensities that ended on their search box (the likelihood is flat there)."""
    out = []
    for name, v in result.values.items():
        lo, hi = _BOX[name]
        if math.log10(v) <= lo + 0.05 or math.log10(v) >= hi - 0.05:
            out.append(name)
    return out
