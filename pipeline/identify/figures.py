"""Figures of the fits in the paper's style: recorded solid, model dashed (paper Fig. 2).

Each function takes a fit's JSON (as returned by the fit and written by
``rwp fit``) and the recordings it came from, and writes ``STEM.png`` and
``STEM.pdf``, one column wide, with the residuals underneath, in the paper's
style (:mod:`pipeline.plotstyle`). :func:`fit_figures` draws the report's set
from the fits' files (``rwp fit figures``), checking each recording is the one
the fit used.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping

import matplotlib.pyplot as plt
import numpy as np

from pipeline.errors import UserError
from pipeline.identify.drop_model import free_response, scaled_plant
from pipeline.identify.fit_results import read_friction, read_motor
from pipeline.identify.fit_recordings import Recording, read_drop, read_step
from pipeline.model.motor import step_response
from pipeline.plotstyle import COLUMN_WIDTH_IN, label_source, legend_above, paper_style, save

if TYPE_CHECKING:
    from matplotlib.figure import Figure

# Paper Fig. 2 caption: "--- numerical result, — experimental result". The recording is drawn
# wide and light so that the dashed model stays visible on top of it.
RECORDED = dict(linestyle="-", color="0.6", linewidth=1.8)
MODEL = dict(linestyle="--", color="black", linewidth=0.9)
RESIDUAL = dict(linestyle="-", color="black", linewidth=0.5)


def _source(rec: Recording) -> str:
    """'drop.csv: virtual rig VRIG-01, firmware 0.1.0, captured 2026-12-13T04:28' from the sidecar."""
    m = rec.meta or {}
    src = m.get("source", {})
    kind = src.get("kind", "recording") if isinstance(src, dict) else str(src)
    kind = {"virtual_rig": "virtual rig", "hardware": "hardware"}.get(kind, kind)
    return (f"{rec.path.name}: {kind} {m.get('rig_id', '')}, firmware {m.get('firmware', '?')}, "
            f"captured {str(m.get('started_utc', '?'))[:16]}")


def _kind(rec: Recording) -> str:
    """'virtual rig' or 'hardware' (the recording's own word otherwise), for the legends."""
    src = (rec.meta or {}).get("source", {})
    kind = src.get("kind", "recording") if isinstance(src, dict) else str(src)
    return {"virtual_rig": "virtual rig", "hardware": "hardware"}.get(kind, kind)


def drop_model_curve(fit: Mapping[str, Any], drop: dict[str, Any], t_s: np.ndarray, dt: float) -> np.ndarray:
    """The fitted model's recorded angle [rad] for one drop on times ``t_s`` [s]."""
    p = scaled_plant(fit["G_over_I"], fit["Cv_over_I"], fit["Cc_over_I"], fit.get("Cq_over_I", 0.0))
    theta = np.empty(t_s.size)
    omega = np.empty(t_s.size)
    free_response(p, math.radians(drop["theta0_deg"]), math.radians(drop.get("omega0_deg_s", 0.0)),
                  t_s - drop["t_release_s"], dt, theta, omega)
    return theta + math.radians(drop["offset_deg"])


def drop_figure(fit: Mapping[str, Any], rec: Recording, drop: dict[str, Any]) -> Figure:
    """One drop recorded (solid) against the fitted model (dashed), residuals below: the figure,
    open (a notebook shows it; :func:`drop_fit_figure` saves and closes it). Time is from the fitted
    release; angles in degrees, as the paper's Fig. 2."""
    dt = fit.get("assumptions", {}).get("dt", 1e-3)
    t = rec.t_s
    y = rec.columns["theta_rad"]
    model = drop_model_curve(fit, drop, t, dt)
    t_rel = t - drop["t_release_s"]
    w0, w1 = drop["window_s"]
    shown = (t >= w0 - 0.05 * (w1 - w0)) & (t <= w1 + 0.05 * (w1 - w0))
    used = (t >= w0) & (t <= w1)
    with paper_style():
        fig, (ax, axr) = plt.subplots(2, 1, figsize=(COLUMN_WIDTH_IN, 3.0), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 1.2], "hspace": 0.08})
        ax.plot(t_rel[shown], np.degrees(y[shown]), label=f"{rec.path.stem}, recorded ({_kind(rec)})", **RECORDED)
        ax.plot(t_rel[shown], np.degrees(model[shown]), label=f"identified model: $C_v$ = {fit['Cv']:.3g} N m s/rad, "
                f"$C_c$ = {fit['Cc']:.3g} N m ({fit['wheels']} wheels)", **MODEL)
        ax.set_ylabel(r"$\theta$ [deg]")
        legend_above(ax, ncol=1)     # above the axes: a decaying swing fills every corner of them
        axr.plot(t_rel[used], np.degrees(y[used] - model[used]), **RESIDUAL)
        axr.set_ylabel("residual [deg]")
        axr.set_xlabel("Time after release [s]")
        label_source(axr, _source(rec))
        fig.align_ylabels((ax, axr))
    return fig


def drop_fit_figure(fit: Mapping[str, Any], recordings: list[Recording], path_stem: str | Path) -> list[Path]:
    """:func:`drop_figure` of each drop, saved: ``STEM_<i>.png/.pdf`` (``i`` from 1, in the fit's
    order). Returns the paths written."""
    stem = Path(path_stem)
    paths = []
    for i, (rec, drop) in enumerate(zip(recordings, fit["drops"]), start=1):
        with paper_style():
            paths += save(drop_figure(fit, rec, drop), stem.with_name(f"{stem.name}_{i}"))
    return paths


def _step_model(fit: Mapping[str, Any], st: dict[str, Any], t: np.ndarray) -> np.ndarray:
    """The fitted response of one step, in the fit's own model (first order or a second-order one)."""
    from pipeline.identify import motor_models

    name = fit.get("model", "first")
    if name == "first":
        return step_response(t, st["v_after_V"], fit["K"], fit["tau"], fit["dead_time"], st["t_step_s"],
                             st["w0_rad_s"])
    V = st["v_after_V"]
    w_inf = fit["K"] * (V - np.copysign(fit.get("V0", 0.0), V))
    u = t - st["t_step_s"] - fit["dead_time"]
    return motor_models.response(name, u, st["w0_rad_s"], w_inf - st["w0_rad_s"], fit["tau"],
                                 fit.get(motor_models.EXTRA[name], 0.0))[0]  # type: ignore[arg-type]  # None: no extra


def step_figure(fit: Mapping[str, Any], recordings: list[Recording]) -> Figure:
    """Motor steps recorded (solid) against the fit (dashed), residuals below: one figure with
    every step of the fit, open (:func:`step_fit_figure` saves and closes it)."""
    with paper_style():
        fig, (ax, axr) = plt.subplots(2, 1, figsize=(COLUMN_WIDTH_IN, 3.0), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 1.2], "hspace": 0.08})
        for k, (rec, st) in enumerate(zip(recordings, fit["steps"])):
            t = rec.t_s
            w = rec.columns["omega_rad_s"]
            model = _step_model(fit, st, t)
            ax.plot(t, w, label=f"recorded ({_kind(rec)})" if k == 0 else None, **RECORDED)
            name = fit.get("model", "first")
            what = "first-order fit" if name == "first" else f"{name} fit"
            ax.plot(t, model, label=f"{what}, wheel {fit['wheel']}: K = {fit['K']:.4g} rad/(V s), "
                    f"$\\tau$ = {fit['tau']:.3g} s" if k == 0 else None, **MODEL)
            ax.annotate(f"{st['v_after_V']:.2f} V", (t[-1], model[-1]), xytext=(-2, -4), textcoords="offset points",
                        fontsize=6, ha="right", va="top")
            axr.plot(t, w - model, **RESIDUAL)
        ax.set_ylabel(r"$\dot\beta$ [rad/s]" if fit["wheel"] == 2 else r"$\dot\alpha$ [rad/s]")
        legend_above(ax, ncol=1)
        axr.set_ylabel("residual [rad/s]")
        axr.set_xlabel("Time [s]")
        label_source(axr, "; ".join(_source(r) for r in recordings))
        fig.align_ylabels((ax, axr))
    return fig


def step_fit_figure(fit: Mapping[str, Any], recordings: list[Recording], path_stem: str | Path) -> list[Path]:
    """:func:`step_figure`, saved: ``STEM.png/.pdf``. Returns the paths written."""
    with paper_style():
        return save(step_figure(fit, recordings), Path(path_stem))


def _recordings(fit: Mapping[str, Any], reader: Callable[[str], Recording], where: Path) -> list[Recording]:
    recs = []
    for src in fit["sources"]:
        rec = reader(src["file"])
        if rec.sha256 != src["sha256"]:
            raise UserError(f"{src['file']}: changed since the fit in {where} (sha256 differs); rerun the fit")
        recs.append(rec)
    return recs


def fit_figures(friction_path: Path | None, motor_path: Path | None, out_dir: Path) -> list[Path]:
    """``fig2_drop_fit_<i>`` (every drop of the friction fit) and ``motor_step_fit`` (the motor fit's
    steps) under ``out_dir``, from the fits' JSON and the recordings they name; returns the paths.

    A recording changed since its fit (sha256 differs) is refused: the figure would not show the fit.
    """
    paths: list[Path] = []
    if friction_path:
        friction = read_friction(friction_path)
        paths += drop_fit_figure(friction, _recordings(friction, read_drop, friction_path),
                                 Path(out_dir) / "fig2_drop_fit")
    if motor_path:
        motor = read_motor(motor_path)
        paths += step_fit_figure(motor, _recordings(motor, read_step, motor_path), Path(out_dir) / "motor_step_fit")
    return paths
