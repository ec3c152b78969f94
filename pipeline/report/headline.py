"""The headline numbers: the few a person compares between two runs (DVC's metrics file).

``reports/metrics.json`` holds every number the report's tables show (some six hundred);
``reports/headline.json`` holds 38, small enough for ``dvc metrics show`` and ``dvc exp show``
to read at a glance: for each law and each set of trials (``published``: the paper's gains and
raw finite differences; ``tuned``: the retuned gains and estimator) the mean over the repeats of
IAE [deg s], ITAE [deg s^2], the RMS voltage [V] over both motors and the RMS voltage after
recovery [V] (from ``sim.recovery_s`` on), and the identified friction, inertia and motor values
with their standard errors (SI units, as ``friction.json`` and ``motor.json``).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

LAWS = ("smc", "pd", "pid")
SETS = ("published", "tuned")
IDENTIFIED = ("Cv", "Cc", "I", "K", "tau", "Ra", "b")


def rms_both(m: Mapping[str, float]) -> float:
    """The RMS voltage over both motors [V]: ``sqrt((rms_a^2 + rms_b^2) / 2)``."""
    return math.sqrt((m["rms_v_alpha"] ** 2 + m["rms_v_beta"] ** 2) / 2.0)


def headline(trial_m: Mapping[str, Mapping[str, Mapping[str, float]]],
             ident_rows: list[Mapping[str, Any]] | None) -> dict[str, Any]:
    """The headline mapping from the report's trial metrics (``{set: {law: {index: mean}}}``) and its
    identification rows (``parameter``, ``identified``, ``stderr``); a set, law or parameter the
    run has not got is left out, never filled in."""
    out: dict[str, Any] = {}
    for name in SETS:
        laws = {law: {"iae": m["iae"], "itae": m["itae"], "rms_v": rms_both(m),
                      "rms_v_after_recovery": m["rms_v_after_recovery"]}
                for law in LAWS if (m := (trial_m.get(name) or {}).get(law))}
        if laws:
            out.setdefault("trial", {})[name] = laws
    rows = {r["parameter"]: r for r in ident_rows or []}
    identified = {}
    for key in IDENTIFIED:
        if key in rows and rows[key].get("identified") is not None:
            identified[key] = rows[key]["identified"]
            identified[f"{key}_stderr"] = rows[key].get("stderr")
    if identified:
        out["identified"] = identified
    return out
