"""Known-truth motor steps with what real rigs add: a current limit, an armature inductance, a
Coulomb torque in the motor, and speed sensors that lag, saturate, drift or break.

The wheel is integrated as the physical motor (``scipy.integrate.solve_ivp``,
tight tolerances), not through the fit's closed forms:

    La i' = V - Ra i - Kv w   (i clamped to +-i_max; La = 0: i = clip((V - Kv w)/Ra))
    J w'  = Kt i - b w - Tc   (from rest the wheel stays until Kt i exceeds Tc)

and read through a sensor: ``ideal`` (the speed at the sample), ``tach`` (a
pulse per ``2 pi / ppr``; the mean speed over the last pulse interval, edges
stamped to 4 us, held, 0.1 rad/s display steps) or ``encoder`` (counts per
revolution, speed from the count change over a sample). Then an optional
plateau (``saturate_rad_s``), counts lost above a ceiling (``lost_counts_above_rad_s``:
above it the reading folds back, ``2 L - w``, as a decoder that misses edges reads a
faster wheel as a slower one), a collapse of the reading from ``collapse_at_s`` (a
corrupt log), white and AR(1)-correlated noise and outlier spikes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp


@dataclass(frozen=True)
class MotorTruth:
    """The physical motor and wheel (SI)."""

    J: float = 6.5e-4
    Kt: float = 0.0063
    Kv: float = 0.0063
    Ra: float = 1.2
    b: float = 6.0e-5
    La: float = 0.0          # armature inductance [H]
    i_max: float = math.inf  # driver current limit [A]
    Tc: float = 0.0          # Coulomb torque in the motor [N m]

    @property
    def K(self) -> float:
        return (self.Kt / self.Ra) / (self.Kt * self.Kv / self.Ra + self.b)

    @property
    def tau(self) -> float:
        return self.J / (self.Kt * self.Kv / self.Ra + self.b)

    @classmethod
    def from_K_tau(cls, K: float, tau: float, J: float = 6.5e-4, Kt: float = 0.0063, **kw: float) -> "MotorTruth":
        """The motor with gain ``K`` and time constant ``tau``: ``Kv = Kt``, ``Ra`` and ``b`` to match."""
        damping = J / tau
        Ra = Kt / (K * damping)
        b = damping - Kt * Kt / Ra
        if b < 0:
            raise ValueError(f"K = {K} with Kt = {Kt}: K Kv > 1")
        return cls(J=J, Kt=Kt, Kv=Kt, Ra=Ra, b=b, **kw)


def _simulate(m: MotorTruth, volts: float, t_on: float, t_end: float):
    def rhs(t: float, y: np.ndarray) -> list[float]:
        w, i, _ = y
        V = volts if t >= t_on else 0.0
        if m.La > 0:
            di = (V - m.Ra * i - m.Kv * w) / m.La
            if (i >= m.i_max and di > 0) or (i <= -m.i_max and di < 0):
                di = 0.0
            cur = i
        else:
            di, cur = 0.0, float(np.clip((V - m.Kv * w) / m.Ra, -m.i_max, m.i_max))
        torque = m.Kt * cur - m.b * w
        if w <= 0 and torque <= m.Tc:
            dw = 0.0
        else:
            dw = (torque - m.Tc) / m.J
        return [dw, di, w]

    seg1 = solve_ivp(rhs, (0.0, t_on), [0.0, 0.0, 0.0], rtol=1e-10, atol=1e-10, dense_output=True)
    seg2 = solve_ivp(rhs, (t_on, t_end), seg1.y[:, -1], rtol=1e-9, atol=1e-9, dense_output=True,
                     max_step=0.01)
    return seg1.sol, seg2.sol


def synth_motor_step(truth: MotorTruth, *, volts: float = 6.0, t_step_s: float = 1.0, dead_time_s: float = 0.0,
                     duration_s: float = 30.0, rate_hz: float = 100.0, sensor: str = "ideal",
                     ppr: int = 16, counts_per_rev: int = 4000, noise_rad_s: float = 0.0,
                     ar_noise_rad_s: float = 0.0, ar_time_s: float = 0.0, saturate_rad_s: float | None = None,
                     lost_counts_above_rad_s: float | None = None,
                     collapse_at_s: float | None = None, collapse_to: float = 0.3, outliers: int = 0,
                     seed: int = 0) -> tuple[pd.DataFrame, dict[str, Any]]:
    """A step ``0 -> volts`` at ``t_step_s`` (reaching the motor ``dead_time_s`` later), sampled at
    ``rate_hz``: columns ``t_s``, ``voltage_V``, ``omega_rad_s`` and the sidecar with the truth."""
    rng = np.random.default_rng(seed)
    t = np.arange(round(duration_s * rate_hz) + 1) / rate_hz
    t_on = t_step_s + dead_time_s
    sol1, sol2 = _simulate(truth, volts, t_on, float(t[-1]) + 1.0)

    def state(tt: np.ndarray) -> np.ndarray:
        tt = np.asarray(tt, float)
        out = np.empty((3, tt.size))
        a = tt < t_on
        out[:, a] = sol1(tt[a]) if a.any() else 0
        out[:, ~a] = sol2(tt[~a]) if (~a).any() else 0
        return out

    if sensor == "ideal":
        omega = state(t)[0]
    elif sensor == "encoder":
        step = 2 * math.pi / counts_per_rev
        counts = np.floor(state(t)[2] / step + 1e-9)
        omega = np.concatenate([[0.0], np.diff(counts) * step * rate_hz])
    elif sensor == "tach":
        step = 2 * math.pi / ppr
        tf = np.arange(0.0, t[-1] + 1e-3, 2e-5)
        phi = np.maximum.accumulate(state(tf)[2])
        n_edges = int(phi[-1] // step)
        edges = np.interp(np.arange(1, n_edges + 1) * step, phi, tf)
        edges = np.floor(edges / 4e-6) * 4e-6
        k = np.searchsorted(edges, t, side="right")          # edges at or before each sample
        omega = np.zeros(t.size)
        ok = k >= 2
        last, prev = edges[np.maximum(k - 1, 0)], edges[np.maximum(k - 2, 0)]
        omega[ok] = step / (last[ok] - prev[ok])
        omega[ok & (t - last > 0.5)] = 0.0                    # the firmware's pulse timeout
        omega = np.round(omega * 10) / 10
    else:
        raise ValueError(sensor)
    if lost_counts_above_rad_s is not None:
        L = lost_counts_above_rad_s
        omega = np.where(omega > L, np.maximum(2 * L - omega, 0.0), omega)
    if saturate_rad_s is not None:
        omega = np.minimum(omega, saturate_rad_s)
    if collapse_at_s is not None:
        late = t >= collapse_at_s
        fade = np.clip((t - collapse_at_s) / 0.5, 0.0, 1.0)
        omega = np.where(late, omega * (1 - (1 - collapse_to) * fade), omega)
    noise = noise_rad_s * rng.standard_normal(t.size)
    if ar_noise_rad_s > 0 and ar_time_s > 0:
        phi_ar = math.exp(-1.0 / (rate_hz * ar_time_s))
        e = ar_noise_rad_s * math.sqrt(1 - phi_ar**2) * rng.standard_normal(t.size)
        ar = np.empty(t.size)
        ar[0] = ar_noise_rad_s * rng.standard_normal()
        for j in range(1, t.size):
            ar[j] = phi_ar * ar[j - 1] + e[j]
        noise = noise + ar
    omega = omega + np.where(t >= t_step_s, noise, noise * (sensor == "ideal"))
    if outliers:
        idx = rng.choice(np.flatnonzero(t > t_step_s), size=outliers, replace=False)
        omega[idx] += rng.choice([-1, 1], size=outliers) * 0.3 * abs(truth.K * volts)
    voltage = np.where(t >= t_step_s, volts, 0.0)
    meta = {
        "source": "virtual rig (simulation: pipeline.sim.synthetic_steps)", "experiment": "motor step",
        "rate_hz": rate_hz, "seed": seed, "sensor": sensor,
        "faults": {"saturate_rad_s": saturate_rad_s, "lost_counts_above_rad_s": lost_counts_above_rad_s,
                   "collapse_at_s": collapse_at_s},
        "truth": {"K": truth.K, "tau": truth.tau, "dead_time": dead_time_s, "Kt": truth.Kt, "Kv": truth.Kv,
                  "Ra": truth.Ra, "b": truth.b, "J": truth.J, "tau_e": truth.La / truth.Ra,
                  "accel_max": truth.Kt * truth.i_max / truth.J if math.isfinite(truth.i_max) else None,
                  "V0": truth.Tc * truth.Ra / truth.Kt},
    }
    return pd.DataFrame({"t_s": t, "voltage_V": voltage, "omega_rad_s": omega}), meta
