"""The paper's Figures 5-8 regenerated from recorded runs (simulated or trials), with their captions.

Each drawing function takes recordings as DataFrames with the simulator's
column names (``t_s``, ``theta_rad``, ``v_alpha_V``, ...) and writes
``stem.png`` and ``stem.pdf``; beside it a ``*_caption`` function computes the
caption from the same data: what is drawn, and, where the paper states the
figure's features in words (Fig. 5: time to upright; Fig. 6: which motor's
voltage is higher and steadier; Fig. 8: the reaching time), the paper's words,
our number and whether they agree. Every figure keeps its data inside its axes
and its insets clear of its data (:func:`pipeline.plotstyle.audit`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from pipeline.plotstyle import (COLUMN_WIDTH_IN, EXPERIMENTAL, HEIGHT_IN, LABEL, LINE_STYLE, NUMERICAL, REFERENCE,
                                SLIDING_LINE, clear_inset, label_source, legend_above, paper_style, pid_style, save)
from pipeline.report.stats import settling_time

ORDER = ("pd", "smc", "pid")
# The paper's words read as numbers (Section 5): "less than 3 seconds", "around 5 seconds" (read as
# 4-6 s, one second either side), "approximately at 2 seconds" (read as 1.5-2.5 s, the half second a
# reader resolves on its 10-s axis).
PAPER_SMC_UPRIGHT_S = 3.0
PAPER_OTHERS_UPRIGHT_S = (4.0, 6.0)
PAPER_REACH_S = (1.5, 2.5)
# "very close" voltages (Fig. 6): RMS within 10 % of the larger, our reading of the paper's words
CLOSE_REL = 0.10
RIG_SPAN = 0.5   # rig's-estimate samples drawn up to half the smooth curves' span beyond them


def _style(law: str, n: int) -> dict:
    return pid_style(n) if law == "pid" else LINE_STYLE[law]


def _agree(ok: bool) -> str:
    return "agrees" if ok else "does not agree"


def _mean(y: np.ndarray, t: np.ndarray, window_s: float) -> np.ndarray:
    """Centred moving mean of ``y`` over ``window_s`` [s] (at least one sample)."""
    n = max(1, int(round(window_s / float(np.median(np.diff(t))))))
    return pd.Series(y).rolling(n, center=True, min_periods=1).mean().to_numpy()


def upright_s(df: pd.DataFrame, band_deg: float) -> float:
    """Time to upright [s]: when ``|theta|`` enters ``band_deg`` for good (the report's settling time)."""
    return settling_time(df["t_s"].to_numpy(), np.degrees(df["theta_rad"].to_numpy()), band_deg)


# ---- Fig. 5: the angle

def fig5_angle(runs: Mapping[str, pd.DataFrame], source: str, stem: Path) -> list[Path]:
    """Fig. 5: pendulum angle against time for the three laws, one run each."""
    import matplotlib.pyplot as plt

    with paper_style():
        fig, ax = plt.subplots(figsize=(COLUMN_WIDTH_IN, HEIGHT_IN))
        for law in (law for law in ORDER if law in runs):
            df = runs[law]
            ax.plot(df["t_s"], np.degrees(df["theta_rad"]), label=LABEL[law], zorder=2, **_style(law, len(df)))
        ax.axhline(0, color="0.4", lw=0.4, gid=REFERENCE)
        ax.set_xlabel("Time [s]")
        ax.set_ylabel(r"$\theta$ [deg]")
        ax.set_xlim(0, max(float(df["t_s"].iloc[-1]) for df in runs.values()))
        legend_above(ax)
        label_source(ax, source)
        return save(fig, stem)


def fig5_panels(runs: Mapping[str, list[pd.DataFrame]], kind_word: str, stem: Path,
                mean_window_s: float = 0.1) -> list[Path]:
    """Fig. 5 of trials: one panel per law, the repeats' 100 ms mean as a line and their min-max as a band.

    A quantised angle dithers by a code; overlaid raw, three laws make one black band.
    """
    import matplotlib.pyplot as plt

    laws = [law for law in ORDER if runs.get(law)]
    with paper_style():
        fig, axes = plt.subplots(len(laws), 1, figsize=(COLUMN_WIDTH_IN, 1.05 * len(laws) + 0.6), sharex=True,
                                 sharey=True, squeeze=False)
        for ax, law in zip(axes[:, 0], laws):
            frames = runs[law]
            t = frames[0]["t_s"].to_numpy()
            ys = np.array([_mean(np.interp(t, df["t_s"].to_numpy(), np.degrees(df["theta_rad"].to_numpy())),
                                 t, mean_window_s) for df in frames])
            ax.fill_between(t, ys.min(axis=0), ys.max(axis=0), color="0.75", lw=0,
                            label=f"{len(frames)} repeats, min-max")
            ax.plot(t, ys.mean(axis=0), **{**_style(law, t.size), "linewidth": 0.9},
                    label=f"{LABEL[law]}, mean ({kind_word})")
            ax.axhline(0, color="0.4", lw=0.4, gid=REFERENCE)
            ax.set_ylabel(r"$\theta$ [deg]")
            ax.legend(loc="upper right", fontsize=6)
        axes[-1, 0].set_xlabel(f"Time [s] ({1e3 * mean_window_s:.0f} ms mean)")
        axes[-1, 0].set_xlim(0, float(t[-1]))
        fig.tight_layout(h_pad=0.3)
        return save(fig, stem)


def fig5_caption(runs: Mapping[str, Sequence[pd.DataFrame]], band_deg: float) -> str:
    """Fig. 5's check: time to upright per law against the paper's "SMC < 3 s, the others about 5 s".

    ``runs``: the recordings the figure draws, per law (one or several repeats);
    ``band_deg``: the settling band [deg] (the report's: one ADC code plus the noise).
    """
    times = {law: [upright_s(df, band_deg) for df in runs[law]] for law in ORDER if runs.get(law)}

    def words(ts: list[float]) -> str:
        return f"{np.mean(ts):.2f} s" + (f" ({min(ts):.2f}-{max(ts):.2f})" if len(ts) > 1 else "")

    mean = {law: float(np.mean(ts)) for law, ts in times.items()}
    ours = ", ".join(f"{LABEL[law]} {words(ts)}" for law, ts in times.items())
    unsettled = [LABEL[law] for law in times
                 if any(upright_s(df, band_deg) >= float(df["t_s"].iloc[-1]) for df in runs[law])]
    n = max(len(ts) for ts in times.values())
    parts = [f"Time to upright (|θ| within ±{band_deg:.2f} deg for good"
             + (f"; mean, min-max over {n} repeats" if n > 1 else "") + f"): {ours}"
             + (f" (not upright by the record's end, its end counted: {', '.join(unsettled)})" if unsettled else "")
             + "."]
    if "smc" in mean:
        parts.append(f"Paper: the SMC upright in less than {PAPER_SMC_UPRIGHT_S:g} s; ours {mean['smc']:.2f} s: "
                     f"{_agree(mean['smc'] < PAPER_SMC_UPRIGHT_S)}.")
    others = {law: m for law, m in mean.items() if law != "smc"}
    if others:
        lo, hi = PAPER_OTHERS_UPRIGHT_S
        inside = all(lo <= m <= hi for m in others.values())
        parts.append(f"Paper: the other two about 5 s (read as {lo:g}-{hi:g} s); ours "
                     + ", ".join(f"{LABEL[law]} {m:.2f} s" for law, m in others.items()) + f": {_agree(inside)}.")
    if "smc" in mean and others:
        first = min(mean, key=mean.get)
        parts.append(f"Paper: the SMC upright first; ours first: {LABEL[first]}: {_agree(first == 'smc')}.")
    return " ".join(parts)


# ---- Fig. 6: the voltages

def fig6_voltage(runs: Mapping[str, pd.DataFrame], wheel: str, source: str, stem: Path,
                 mean_window_s: float | None = None, inset_s: float | None = None) -> list[Path]:
    """Fig. 6a (``wheel="alpha"``) or 6b (``"beta"``): applied motor voltage against time.

    With ``mean_window_s`` [s] (trials, whose PWM switches between the limits) the
    raw samples are drawn faint and their centred moving mean in the laws' styles.
    With ``inset_s`` [s], a lower panel shows the first ``inset_s`` seconds (trials:
    a 10 ms mean), below the full run rather than over its data.
    """
    import matplotlib.pyplot as plt

    sym = r"V_\alpha" if wheel == "alpha" else r"V_\beta"
    column = f"v_{wheel}_V"
    laws = [law for law in ORDER if law in runs]
    short = 0.01 if mean_window_s else None
    with paper_style():
        if inset_s:
            fig, (ax, axz) = plt.subplots(2, 1, figsize=(COLUMN_WIDTH_IN, HEIGHT_IN + 1.2),
                                          gridspec_kw={"height_ratios": [2.2, 1], "hspace": 0.45})
        else:
            fig, ax = plt.subplots(figsize=(COLUMN_WIDTH_IN, HEIGHT_IN))
            axz = None
        for law in laws:
            df = runs[law]
            t, y = df["t_s"].to_numpy(), df[column].to_numpy()
            style = _style(law, len(df))
            if mean_window_s:
                ax.plot(t, y, color="0.82", linewidth=0.3, zorder=1)   # raw PWM voltage, faint
                y = _mean(y, t, mean_window_s)
            else:
                style = {**style, "linewidth": 0.45}
            ax.plot(t, y, label=LABEL[law], zorder=2, **style)
        ax.set_xlabel("Time [s]")
        ax.set_ylabel(rf"${sym}(t)$ [V]" + (f", {1e3 * mean_window_s:.0f} ms mean" if mean_window_s else ""))
        ax.set_xlim(0, max(float(runs[law]["t_s"].iloc[-1]) for law in laws))
        if axz is not None:
            for law in laws:
                df = runs[law]
                sel = (df["t_s"] <= inset_s).to_numpy()
                t, y = df["t_s"].to_numpy(), df[column].to_numpy()
                if short:
                    y = _mean(y, t, short)
                axz.plot(t[sel], y[sel], **{**_style(law, int(sel.sum())), "linewidth": 0.7})
            axz.set_xlim(0, inset_s)
            axz.set_xlabel("Time [s]" + (f" (first {inset_s:g} s, {1e3 * short:.0f} ms mean)" if short else
                                         f" (first {inset_s:g} s)"))
            axz.set_ylabel(rf"${sym}$ [V]")
        legend_above(ax)
        label_source(axz if axz is not None else ax, source)
        return save(fig, stem)


def voltage_features(runs: Mapping[str, pd.DataFrame], wheel: str, band_deg: float) -> dict[str, dict[str, float]]:
    """Per law: RMS of the applied voltage over the run, and its mean and SD once upright [V].

    "Once upright" is after :func:`upright_s` of the same run; a run that never
    settles has no steady part (NaN).
    """
    out = {}
    for law in (law for law in ORDER if law in runs):
        df = runs[law]
        t, v = df["t_s"].to_numpy(), df[f"v_{wheel}_V"].to_numpy()
        t_up = upright_s(df, band_deg)
        steady = v[t >= t_up] if t_up < t[-1] else np.array([])
        out[law] = {"rms_V": float(np.sqrt(np.mean(v ** 2))), "upright_s": t_up,
                    "steady_mean_V": float(steady.mean()) if steady.size else float("nan"),
                    "steady_sd_V": float(steady.std()) if steady.size else float("nan")}
    return out


def fig6_caption(runs: Mapping[str, pd.DataFrame], wheel: str, band_deg: float) -> str:
    """Fig. 6's checks against the paper's words, from the runs the figure draws.

    6a: the SMC's voltage is the higher, the PD's and PID's close once upright,
    the SMC's much steadier; 6b: the three close. "Close": RMS within
    ``CLOSE_REL`` of the larger; "steadier": the smaller SD once upright.
    """
    f = voltage_features(runs, wheel, band_deg)
    rms = ", ".join(f"{LABEL[law]} {m['rms_V']:.2f}" for law, m in f.items())
    sd = ", ".join(f"{LABEL[law]} " + (f"{m['steady_sd_V']:.2f}" if np.isfinite(m["steady_sd_V"]) else
                                        "- (never upright)") for law, m in f.items())
    parts = [f"RMS voltage over the run [V]: {rms}; its SD once upright [V]: {sd}."]
    close = lambda a, b: abs(a - b) <= CLOSE_REL * max(abs(a), abs(b))  # noqa: E731
    if wheel == "alpha" and "smc" in f and len(f) > 1:
        top = max(f, key=lambda law: f[law]["rms_V"])
        parts.append(f"Paper (Fig. 6a): the SMC applies the higher voltage; ours the highest RMS: {LABEL[top]}: "
                     f"{_agree(top == 'smc')}.")
        if "pd" in f and "pid" in f:
            a, b = f["pd"]["steady_sd_V"], f["pid"]["steady_sd_V"]
            ra, rb = (float(np.sqrt(f[k]["steady_sd_V"] ** 2 + f[k]["steady_mean_V"] ** 2)) for k in ("pd", "pid"))
            parts.append(f"Paper: once upright the PD's and PID's voltages very close; ours RMS once upright "
                         f"{ra:.2f} and {rb:.2f} V: {_agree(bool(np.isfinite(a) and np.isfinite(b) and close(ra, rb)))}.")
        steady = {law: m["steady_sd_V"] for law, m in f.items() if np.isfinite(m["steady_sd_V"])}
        if "smc" in steady and len(steady) > 1:
            calm = min(steady, key=steady.get)
            parts.append(f"Paper: the SMC's voltage much steadier; ours the steadiest once upright: {LABEL[calm]}: "
                         f"{_agree(calm == 'smc')}.")
    elif wheel == "beta" and len(f) > 1:
        vals = [m["rms_V"] for m in f.values()]
        parts.append(f"Paper (Fig. 6b): the three very close; ours RMS {min(vals):.2f}-{max(vals):.2f} V "
                     f"(close: within {100 * CLOSE_REL:.0f} % of the larger): {_agree(close(min(vals), max(vals)))}.")
    return " ".join(parts)


# ---- Figs. 7 and 8: the SMC's error space and sliding function

def _kept(y: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """The rig's-estimate samples drawn: within ``RIG_SPAN`` of the smooth curves' span beyond them."""
    span = max(hi - lo, 1e-9)
    return np.isfinite(y) & (y >= lo - RIG_SPAN * span) & (y <= hi + RIG_SPAN * span)


def _limits(*arrays: np.ndarray, pad: float = 0.06) -> tuple[float, float]:
    vals = np.concatenate([np.asarray(a, dtype=float).ravel() for a in arrays])
    vals = vals[np.isfinite(vals)]
    lo, hi = float(vals.min()), float(vals.max())
    d = pad * max(hi - lo, 1e-9)
    return lo - d, hi + d


def _rig_label(kept: np.ndarray) -> str:
    off = int((~kept).sum())
    return "rig's estimate" + (f" ({off} samples off the axes)" if off else "")


RIG_DOTS = dict(linestyle="none", marker=".", markersize=1.2, color="0.6", zorder=1)


def phase_series(smc_numerical: pd.DataFrame, smc_experimental: pd.DataFrame | None) -> dict[str, np.ndarray]:
    """Fig. 7's curves in degrees: simulation, the trial's offline smoothed and its rig's estimate (e, e')."""
    out = {"sim_e": np.degrees(smc_numerical["theta_rad"].to_numpy()),
           "sim_ed": np.degrees(smc_numerical["theta_dot_rad_s"].to_numpy())}
    if smc_experimental is not None:
        out["rig_e"] = np.degrees(smc_experimental["theta_rad"].to_numpy())
        out["rig_ed"] = np.degrees(smc_experimental["theta_dot_hat_rad_s"].to_numpy())
        if "theta_dot_smooth_rad_s" in smc_experimental:
            out["smooth_e"] = np.degrees(smc_experimental["theta_smooth_rad"].to_numpy())
            out["smooth_ed"] = np.degrees(smc_experimental["theta_dot_smooth_rad_s"].to_numpy())
    return out


def fig7_phase(smc_numerical: pd.DataFrame, gamma: float, source: str, stem: Path,
               smc_experimental: pd.DataFrame | None = None, kind_word: str = "trial") -> list[Path]:
    """Fig. 7: error configuration space (e, e') of the SMC with the sliding line ``e' = -gamma e``.

    Every smooth curve in full (simulation; the trial's offline smoothed rate);
    the rig's own estimate as its samples (dots: the angle is quantised), those
    beyond half the smooth curves' span counted in the legend rather than
    stretching the axes. Inset: the neighbourhood of the origin (a quarter of
    each axis' extent), where the sliding ends.
    """
    import matplotlib.pyplot as plt

    s = phase_series(smc_numerical, smc_experimental)
    smooth_e = [s["sim_e"]] + ([s["smooth_e"]] if "smooth_e" in s else [])
    smooth_ed = [s["sim_ed"]] + ([s["smooth_ed"]] if "smooth_ed" in s else [])
    ylo, yhi = _limits(*smooth_ed, pad=0.0)
    kept = _kept(s["rig_ed"], ylo, yhi) if "rig_e" in s else None
    rig_e = [s["rig_e"][kept]] if kept is not None else []
    rig_ed = [s["rig_ed"][kept]] if kept is not None else []
    xlim, ylim = _limits(*smooth_e, *rig_e), _limits(*smooth_ed, *rig_ed)
    with paper_style():
        fig, ax = plt.subplots(figsize=(COLUMN_WIDTH_IN, HEIGHT_IN + 0.5))

        def draw(a, xw=None, yw=None):
            def win(e, ed):
                if xw is None:
                    return e, ed
                ok = (e >= xw[0]) & (e <= xw[1]) & (ed >= yw[0]) & (ed <= yw[1])
                return np.where(ok, e, np.nan), np.where(ok, ed, np.nan)
            if kept is not None:
                a.plot(*win(rig_e[0], rig_ed[0]), label=_rig_label(kept), **RIG_DOTS)
            a.plot(*win(s["sim_e"], s["sim_ed"]), label="simulation", **NUMERICAL)
            if "smooth_e" in s:
                a.plot(*win(s["smooth_e"], s["smooth_ed"]), label=f"{kind_word}, smoothed offline",
                       **{**EXPERIMENTAL, "linewidth": 0.7})
            xl, yl = xw or xlim, yw or ylim
            # the line e' = -gamma e inside the axes: e from both x limits and both y limits
            e0, e1 = max(xl[0], -yl[1] / gamma), min(xl[1], -yl[0] / gamma)
            a.plot([e0, e1], [-gamma * e0, -gamma * e1], label=rf"$\sigma = 0$ ($\gamma$ = {gamma:.3g})",
                   gid=REFERENCE, **SLIDING_LINE)
            a.set_xlim(*xl)
            a.set_ylim(*yl)

        draw(ax)
        ax.set_xlabel(r"$e$ [deg]")
        ax.set_ylabel(r"$\dot e$ [deg/s]")
        legend_above(ax, ncol=2)
        xw = 0.25 * max(abs(xlim[0]), abs(xlim[1]))
        yw = 0.25 * max(abs(ylim[0]), abs(ylim[1]))

        def zoom(a):
            draw(a, (-xw, xw), (-yw, yw))
            a.tick_params(labelsize=6, pad=1)
            a.set_title(f"near the origin, |e| < {xw:.2g} deg", fontsize=6, pad=1)
            a.grid(False)

        clear_inset(ax, zoom, size=(0.36, 0.36))
        label_source(ax, source)
        return save(fig, stem)


def fig7_caption(smc_numerical: pd.DataFrame, gamma: float, smc_experimental: pd.DataFrame | None = None,
                 kind_word: str = "trial") -> str:
    """What Fig. 7 draws, with the error's extent per curve and the rig's samples left off."""
    s = phase_series(smc_numerical, smc_experimental)
    parts = [f"Sliding line σ = 0 (γ = {gamma:.3g} 1/s) dash-dotted; the simulation dashed, e from "
             f"{s['sim_e'].min():.2f} to {s['sim_e'].max():.2f} deg"]
    if "smooth_e" in s:
        parts.append(f"{kind_word} repeat 1 with the offline smoothed rate solid, e from {s['smooth_e'].min():.2f} to "
                     f"{s['smooth_e'].max():.2f} deg")
    if "rig_e" in s:
        ylo, yhi = _limits(*([s["sim_ed"]] + ([s["smooth_ed"]] if "smooth_ed" in s else [])), pad=0.0)
        kept = _kept(s["rig_ed"], ylo, yhi)
        off = int((~kept).sum())
        parts.append("the rig's own rate estimate as grey dots (the angle moves by whole ADC codes)"
                     + (f"; {off} of {kept.size} of its samples, beyond half the smooth curves' span, are left off "
                        f"(up to {np.nanmax(np.abs(s['rig_ed'])):.0f} deg/s)" if off else ""))
    return "; ".join(parts) + ". Inset: the neighbourhood of the origin."


def reach_times(t_s: np.ndarray, sigma: np.ndarray, delta: float) -> tuple[float, float]:
    """When ``|sigma|`` first enters ``delta`` and when it enters for good [s] (NaN: never; the record's
    end: it leaves again before the end)."""
    t_s, inside = np.asarray(t_s, dtype=float), np.abs(np.asarray(sigma, dtype=float)) <= delta
    first = float(t_s[np.argmax(inside)]) if inside.any() else float("nan")
    return first, settling_time(t_s, np.asarray(sigma, dtype=float), delta)


def fig8_sigma(smc_numerical: pd.DataFrame, source: str, stem: Path,
               smc_experimental: pd.DataFrame | None = None, kind_word: str = "trial",
               delta: float | None = None, reach_s: float = 0.15) -> list[Path]:
    """Fig. 8: the sliding function against time; a lower panel shows the first ``reach_s`` [s].

    Smooth curves in full; the rig's estimate as samples, those beyond half the
    smooth curves' span counted in the legend.
    """
    import matplotlib.pyplot as plt

    t = smc_numerical["t_s"].to_numpy()
    sig = smc_numerical["sigma_rad_s"].to_numpy()
    exp = smc_experimental
    te = exp["t_s"].to_numpy() if exp is not None else None
    smooth = exp["sigma_smooth_rad_s"].to_numpy() if exp is not None and "sigma_smooth_rad_s" in exp else None
    rig = exp["sigma_rad_s"].to_numpy() if exp is not None else None
    with paper_style():
        fig, (ax, axz) = plt.subplots(2, 1, figsize=(COLUMN_WIDTH_IN, HEIGHT_IN + 1.2),
                                      gridspec_kw={"height_ratios": [2.2, 1], "hspace": 0.45})
        for a, window in ((ax, None), (axz, reach_s)):
            cut = (lambda tt: tt <= window) if window else (lambda tt: np.ones(tt.size, bool))
            smooth_parts = [sig[cut(t)]] + ([smooth[cut(te)]] if smooth is not None else [])
            lo, hi = _limits(*smooth_parts, *([np.array([-delta, delta])] if delta else []), pad=0.0)
            if delta:
                a.axhspan(-delta, delta, color="0.88", lw=0, zorder=0, gid=REFERENCE,
                          label=rf"$\pm\Delta$ = ±{delta:.3g} rad/s")
            drawn = list(smooth_parts)
            if rig is not None:
                kept = _kept(rig, lo, hi) & cut(te)
                a.plot(te[kept], rig[kept], label=_rig_label(_kept(rig, lo, hi)), **RIG_DOTS)
                drawn.append(rig[kept])
            a.plot(t[cut(t)], sig[cut(t)], label="simulation", **NUMERICAL)
            if smooth is not None:
                a.plot(te[cut(te)], smooth[cut(te)], label=f"{kind_word}, smoothed offline",
                       **{**EXPERIMENTAL, "linewidth": 0.7})
            a.set_ylim(*_limits(*drawn, *([np.array([-delta, delta])] if delta else [])))
            a.set_ylabel(r"$\sigma$ [rad/s]")
        ax.set_xlim(0, float(t[-1]))
        ax.set_xlabel("Time [s]")
        axz.set_xlim(0, reach_s)
        axz.set_xlabel(f"Time [s] (reaching, first {1e3 * reach_s:.0f} ms)")
        legend_above(ax, ncol=2)
        label_source(axz, source)
        return save(fig, stem)


def fig8_caption(smc_numerical: pd.DataFrame, delta: float, smc_experimental: pd.DataFrame | None = None,
                 kind_word: str = "trial") -> str:
    """Fig. 8's check: the reaching time against the paper's "approximately at 2 seconds".

    Reaching: ``|sigma|`` within the boundary layer ``delta`` [rad/s] for good
    (:func:`reach_times`), judged on the trial's offline smoothed sigma (the
    rig's estimate when there is none).
    """
    def words(t, s):
        first, good = reach_times(t, s, delta)
        end = float(np.asarray(t)[-1])
        return first, good, (f"first within ±Δ at {first:.2f} s, " if np.isfinite(first) else "never within ±Δ, ") + \
            (f"for good from {good:.2f} s" if good < end else "not for good within the record")

    parts = []
    _, _, w = words(smc_numerical["t_s"], smc_numerical["sigma_rad_s"])
    parts.append(f"Simulation: {w}")
    judged = None
    exp = smc_experimental
    if exp is not None:
        _, good, w = words(exp["t_s"], exp["sigma_rad_s"])
        parts.append(f"{kind_word}, rig's estimate: {w}")
        judged = ("rig's estimate", good, float(exp["t_s"].iloc[-1]))
        if "sigma_smooth_rad_s" in exp:
            _, good, w = words(exp["t_s"], exp["sigma_smooth_rad_s"])
            parts.append(f"{kind_word}, offline smoothed: {w}")
            judged = ("offline smoothed", good, float(exp["t_s"].iloc[-1]))
    drawn = "Simulation dashed" + ("" if exp is None else f"; {kind_word} repeat 1: the rig's own estimate as grey "
                                   "dots" + (", the offline smoothed sigma solid" if "sigma_smooth_rad_s" in exp else ""))
    text = (f"{drawn}; boundary layer ±Δ = ±{delta:.3g} rad/s shaded; below: the reaching phase. "
            + "; ".join(parts) + ".")
    if judged:
        lo, hi = PAPER_REACH_S
        name, good, end = judged
        ours = f"{good:.2f} s" if good < end else "not within the record"
        text += (f" Paper: the sliding function reached at about 2 s (read as {lo:g}-{hi:g} s); ours "
                 f"({kind_word}, {name}) {ours}: {_agree(bool(good < end and lo <= good <= hi))}.")
    return text


# ---- the comparison of gain sets

HATCH = ("", "////", "....", "xxxx", "\\\\\\\\")
FACE = ("white", "0.85", "0.6", "white", "0.35")
BAR_KEYS = (("itae", r"ITAE [deg s$^2$]"), ("rms_v", "RMS(V) [V], mean of both"))


def _bar(m: Mapping[str, float], key: str) -> tuple[float, float]:
    """A bar's height and its SD (NaN: no spread to draw); RMS(V) the mean of both wheels (its SD the
    mean of theirs, an upper bound)."""
    if key == "rms_v":
        a, b = (_bar(m, k) for k in ("rms_v_alpha", "rms_v_beta"))
        return 0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])
    n = int(m.get("repeats", 1) or 1)
    sd = m.get(f"{key}_std")
    return float(m.get(key, np.nan)), (float(sd) if sd is not None and n > 1 else float("nan"))


def _n(metrics: Mapping[str, Mapping[str, float]]) -> int:
    return max((int(m.get("repeats", 1) or 1) for m in metrics.values()), default=1)


def comparison_bars(groups: Mapping[str, Mapping[str, Mapping[str, float]]], source: str,
                    stem: Path) -> list[Path]:
    """Gain sets side by side, scored alike: ITAE [deg s^2] and mean RMS voltage [V] per law.

    ``groups`` maps a bar label (``"trial, paper gains"``) to ``{law: metrics}``,
    each scored on the measured angle (simulated trials as the trials are);
    ``metrics["repeats"]`` > 1 with a ``<metric>_std`` draws an error bar of
    ±1 SD, and the legend says so with n. The paper's printed values (single,
    no bar) are added last.
    """
    import matplotlib.pyplot as plt

    from pipeline.report.tables import PUBLISHED, PUBLISHED_LABEL

    groups = {**groups, PUBLISHED_LABEL: PUBLISHED}
    with paper_style():
        fig, axes = plt.subplots(2, 1, figsize=(COLUMN_WIDTH_IN, 3.9), sharex=True)
        width = 0.8 / len(groups)
        x = np.arange(len(ORDER))
        for ax, (key, ylabel) in zip(axes, BAR_KEYS):
            for i, (label, metrics) in enumerate(groups.items()):
                bars = [_bar(metrics.get(law, {}), key) for law in ORDER]
                vals, errs = np.array([b[0] for b in bars]), np.array([b[1] for b in bars])
                n = _n(metrics)
                spread = np.isfinite(errs).any()
                ax.bar(x + (i - (len(groups) - 1) / 2) * width, vals, width,
                       yerr=np.nan_to_num(errs) if spread else None,
                       label=label + (f" (±1 SD, n = {n})" if spread else (" (one value)" if label != PUBLISHED_LABEL
                                                                          else "")),
                       color=FACE[i % len(FACE)], hatch=HATCH[i % len(HATCH)],
                       edgecolor="black", linewidth=0.5, error_kw=dict(lw=0.6, capsize=1.5))
            ax.set_ylabel(ylabel)
            ax.grid(axis="x", visible=False)
            ax.set_xlim(-0.5, len(ORDER) - 0.5)
            ax.margins(y=0.08)
        axes[1].set_xticks(x, [LABEL[law] for law in ORDER])
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="upper center", ncol=1, fontsize=6, bbox_to_anchor=(0.5, 1.0))
        fig.tight_layout(rect=(0, 0, 1, 1 - 0.035 * len(groups)), h_pad=0.4)
        label_source(axes[1], source)
        return save(fig, stem)


def comparison_caption(groups: Mapping[str, Mapping[str, Mapping[str, float]]]) -> str:
    """What the comparison's bars and error bars are, with each group's n."""
    ns = ", ".join(f"{label} n = {_n(m)}" for label, m in groups.items())
    return ("Every bar scored alike, on the measured (ADC) angle and the applied voltages: the simulated trials as "
            f"the trials are. Bars: the mean over repeats ({ns}); error bars ±1 standard deviation over the repeats, "
            "drawn only where there are repeats (RMS(V): the mean of the two wheels' SDs, an upper bound); the "
            "paper's printed values are single numbers, without a bar.")
