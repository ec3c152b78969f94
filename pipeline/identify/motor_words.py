"""The motor fit's findings in words: each warning and note, and the verdict's reason.

The checks (:mod:`pipeline.identify.motor_findings`) say what they found in numbers; this is the
one place those numbers become the sentences ``motor.json`` holds (``warnings``, ``notes``,
``verdict_reason``, each step's ``warnings``), each naming its cause and what to do about it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

from pipeline.identify.motor_findings import MotorFinding
from pipeline.identify.motor_models import DESCRIBE


def _ceiling(about: str, v: Mapping[str, Any]) -> str:
    rate = (f" ({v['count_rate_per_s']:.0f} counts/s at {v['counts_per_rev']:g} counts per revolution)"
            if v["counts_per_rev"] is not None else "")
    at = ", ".join(f"{x:g}" for x in v["voltages_V"])
    return (f"{about}: the readings stop at {v['level_rad_s']:.4g} rad/s{rate} in the steps at {at} V, whatever "
            f"the voltage: a speed-sensor ceiling, not the motor (it saturates or loses counts above "
            f"it); the samples at and above it are left out; step at {v['v_max_V']:.3g} V or less "
            f"(K V below the ceiling), or use a sensor that counts faster (fewer counts per "
            f"revolution, a hardware counter)")


def _disagree(about: str, v: Mapping[str, Any]) -> str:
    return (f"{about}: the steps disagree on {v['parameter']} ({', '.join(f'{x:.4g}' for x in v['values'])}; "
            f"{v['birge_ratio']:.1f} times their standard errors, p = {v['p_value']:.2g}): its stderr is "
            f"widened by that ratio")


_WORDS: dict[str, Callable[[str, Mapping[str, Any]], str]] = {
    "step_left_out": lambda a, v: f"{v['refusal']}: the step is left out",
    "sensor_saturates": lambda a, v: (
        f"{a}: the speed stops at a plateau of {v['plateau_rad_s']:.4g} rad/s without slowing first "
        f"(its slope 2 noise bands below it {v['arrival_slope']:.2f} of its slope 8 bands below; a lag settling "
        f"would give about 1/4): the speed sensor saturates; its {v['samples_left_out']} samples there are "
        "left out"),
    "speed_falls": lambda a, v: (
        f"{a}: the speed falls from {v['from_rad_s']:.4g} to {v['to_rad_s']:.4g} rad/s after "
        f"t = {v['t_cut_s']:.4g} s, during the step (a slip, a brown-out or a corrupt log): "
        f"the samples after it are left out"),
    "reading_collapses": lambda a, v: (
        f"{a}: the reading rises to {v['peak_rad_s']:.4g} rad/s and collapses to {v['to_rad_s']:.4g} rad/s "
        f"while still rising (its slope near the top {v['arrival_slope']:.2f} of what it was, a lag's "
        "would be about 1/4), during "
        "the step: a speed sensor that loses counts above its ceiling, or a corrupt log; "
        f"the samples from t = {v['t_cut_s']:.4g} s on are left out"),
    "sensor_ceiling": _ceiling,
    "k_extrapolated": lambda a, v: (
        f"{a}: K V = {v['kv_rad_s']:.4g} rad/s lies {v['beyond']:.0%} beyond the last speed "
        f"seen ({v['last_rad_s']:.4g} rad/s) and no step settles below the sensor's limit, so K rests on "
        f"the shape of the rise alone (step below the limit to measure it)"),
    "structured_residual": lambda a, v: (
        f"{a}: the residuals of the first-order fit are structured (not first order): "
        f"the {DESCRIBE[v['model']]} fits better (BIC lower by {v['bic_gap']:.0f} on "
        f"{v['n_effective']:.0f} effective samples); K and tau are that model's"),
    "not_converged": lambda a, v: (
        f"{a}: the step fit stopped short of its optimum even after restarts (a Gauss-Newton "
        f"step would still gain {v['gain_variances']:.2g} residual variances): the step left is added to the "
        "stderrs (stderr_optimiser)"),
    "dead_time_at_upper": lambda a, v: (
        f"{a}: the dead time is pinned at its upper bound {v['dead_time_s']:.4g} s: "
        f"the speed barely moves in the record"),
    "dead_time_at_lower": lambda a, v: (
        f"{a}: the dead time is pinned at its lower bound (-1 sample): the speed moves "
        f"before the log shows the voltage (misaligned columns?)"),
    "dead_zone": lambda a, v: (
        f"{a}: K depends on the voltage: the steady speeds follow w_ss = K (V - V0) with "
        f"V0 = {v['V0_V']:.3g} +- {v['V0_stderr_V']:.2g} V (a dead zone, or Coulomb friction "
        f"in the motor), not K V; K and tau are from the fit with V0"),
    "steps_disagree": _disagree,
    "drag_negative_rated": lambda a, v: (
        f"{a}: K Kv = {v['K_Kv']:.4f} > 1 makes the drag b = {v['b']:.3g} N m s/rad negative "
        f"under the assumption Kt = Kv from the rated no-load speed ({v['no_load_rpm']:g} rpm at "
        f"{v['v_rated_V']:g} V): the wheel outruns it; check motor.no_load_rpm or the speed's scale"),
    "drag_negative_measured": lambda a, v: (
        f"{a}: b = {v['b']:.3g} N m s/rad < 0 under the measured Ra = {v['Ra_measured']:g} "
        f"ohm (--ra-measured): with it Kt^2/Ra exceeds J/tau; the ohmmeter reading is too high "
        f"(the leads' or a driver's resistance included?) or J is off"),
    "ra_not_positive": lambda a, v: f"{a}: Ra = {v['Ra']:.3g} ohm <= 0 under the assumption {v['assumption']}",
    "extra_undetermined": lambda a, v: (
        f"{a}: {v['term']} = {v['value']:.3g} has no standard error (at its bound): "
        f"the {v['model']} model's extra term is not determined by these steps; compare the "
        f"first-order candidate"),
    "plateau_below_ceiling": lambda a, v: (
        f"{a}: its plateau of {v['plateau_rad_s']:.4g} rad/s lies just below the sensor's ceiling "
        f"({v['ceiling_rad_s']:.4g} rad/s) but is settled onto as a lag settles: a steady speed, not "
        f"a saturation, and kept (K V = {v['kv_rad_s']:.4g} +- {v['kv_stderr_rad_s']:.2g} rad/s)"),
    "drag_near_zero": lambda a, v: f"K Kv = {v['K_Kv']:.4f} exceeds 1 by less than 2 stderr: drag consistent with zero",
}


def warning_text(finding: MotorFinding) -> str:
    """One finding in words: what was found, in its numbers, its cause and the remedy."""
    return _WORDS[finding.kind](finding.about, finding.values)


def describe(findings: Iterable[MotorFinding]) -> dict[str, list[str]]:
    """The findings in words, in their order: ``warnings`` (what makes the fit a misfit) and ``notes``."""
    found = list(findings)
    return {"warnings": [warning_text(f) for f in found if not f.is_note],
            "notes": [warning_text(f) for f in found if f.is_note]}


def verdict_reason(findings: Iterable[MotorFinding], rmse_rad_s: float) -> str:
    """The verdict's one line: the first warning, or the good fit's residual [rad/s]."""
    warnings = describe(findings)["warnings"]
    return warnings[0] if warnings else f"first-order fit within its residuals; RMS {rmse_rad_s:.3g} rad/s"
