"""The one written precision of every number the project writes (JSON, the tuned YAML, CSV).

:func:`rounded` takes a result to the digits it is written with: :data:`RESULT_DIGITS`
significant digits, a fit's statistics :data:`STDERR_DIGITS`, a log-likelihood or BIC
:data:`LIKELIHOOD_DECIMALS` decimals, and a value with its standard error beside it to that
error's last digit. :mod:`pipeline.atomic_files` writes through it.
"""

from __future__ import annotations

import math
import re
from typing import Any


RESULT_DIGITS = 8
"""Significant digits of every number the project writes (JSON, YAML, CSV), unless a rule
below says fewer.

Far below any value's uncertainty (the best-known value, the motor gain ``K``, is known to about
1e-4; simulated indices move by 1e-3 with the ADC's quantum; tuned gains are equally good over
percents), far above floating-point noise: a fit or a simulation that differs in its 13th digit
on another CPU, BLAS or numba build writes the same bytes, so DVC reruns nothing downstream.
A value within noise of a rounding boundary can still flip its last digit (the table-maker's
dilemma): with relative noise ``d`` the chance is at most ``2 d 10**(RESULT_DIGITS - 1)`` per
value, 2e-5 for noise in the 13th digit and 2e-4 for a 1e-12 change of a fit's data (what the
tests apply), so a result of a hundred numbers rewrites the same bytes but for about one time in
fifty. Ten digits would leave it at one time in two under the tests' change."""

STDERR_DIGITS = 4
"""Significant digits of a standard error and of the other statistics and diagnostics of a fit
(:data:`STATISTICS`).

A standard error (an RMS, a p-value, a correlation, a spread) is itself uncertain by about
``1/sqrt(2 n)`` (1 % for 5,000 samples; tens of % for three repeats), and it is computed from
the residuals and the Jacobian, which magnify the data's last-digit changes a hundredfold (a
1e-12 change of a drop's angles moves its standard errors, z-scores and starting guesses in the
10th digit). Four digits are far below the first and far above the second. A value with a
standard error beside it is written to the decimal place of that error's last digit
(``55.311279 +- 0.006472``), never to more than :data:`RESULT_DIGITS` significant digits:
digits below it are noise by the fit's own account, which for a value near zero (an offset, a
dead time) is most of them."""

LIKELIHOOD_DECIMALS = 2
"""Decimal places of a log-likelihood or an information criterion (:data:`LIKELIHOODS`).

Only their differences on the same data mean anything, and a difference of 0.1 is already
immaterial (a BIC difference of 10 is decisive); a sum over ``n`` samples moves with the data by
``n`` times a residual's change (5e-6 over a drop fit's 8,000 samples for 1e-12 of its angles),
which ten significant digits of -51379 (1e-5) would show."""

STATISTICS = re.compile(r"(^|_)(stderr|std|rmse|p_value|correlation|pattern|z|rel_dev|n_eff|n_effective"
                        r"|initial|initial_guess)(_|$)")
"""Keys whose numbers (a mapping's, all of them) are statistics or diagnostics of a fit, at
:data:`STDERR_DIGITS`: ``K_stderr``, ``stderr``, ``stderr_iid``, ``offset_stderr_deg``, a spread
(``iae_std``, ``std``), ``rmse_deg``, ``p_value``, ``correlation``, ``pattern_deg`` (the
residuals' structure), a z-score or relative deviation from a hypothesis (``z_free``,
``rel_dev_free``), effective sample counts, a search's starting point (``initial``)."""

LIKELIHOODS = re.compile(r"(^|_)(bic|aic|log_likelihood)(_|$)")
"""Keys whose numbers are log-likelihoods or information criteria, at :data:`LIKELIHOOD_DECIMALS`."""

_UNITS = frozenset({"s", "deg", "rad", "V", "Nm", "counts", "rad_s", "deg_s", "rad_s2", "ohm"})
"""Unit suffixes of the project's names (:mod:`pipeline.recording`), for :func:`_stderr_keys`."""


def _lead(x: float) -> int:
    """The decimal exponent of ``x``'s leading digit."""
    return math.floor(math.log10(abs(x)))


def round_sig(x: float, digits: int = RESULT_DIGITS) -> float:
    """``x`` to ``digits`` significant digits, correctly rounded (printf's ``%.{digits}g``);
    ``-0.0`` becomes ``0.0``, NaN and infinities stay."""
    if not math.isfinite(x) or x == 0:
        return 0.0 if x == 0 else x
    return float(f"{x:.{digits}g}") + 0.0


def round_place(x: float, place: int) -> float:
    """``x`` to the decimal place ``10**place`` and to no more than :data:`RESULT_DIGITS`
    significant digits."""
    if not math.isfinite(x) or x == 0:
        return round_sig(x)
    place = max(place, _lead(x) - (RESULT_DIGITS - 1))
    return round(x, -place) + 0.0 if place <= 0 else round_sig(round(x / 10.0 ** place) * 10.0 ** place)


def stderr_place(stderr: float | None) -> int | None:
    """The decimal place of the last of :data:`STDERR_DIGITS` significant digits of ``stderr``
    (None when it is not a positive finite number)."""
    if stderr is None or not (math.isfinite(stderr) and stderr > 0):
        return None
    return _lead(round_sig(stderr, STDERR_DIGITS)) - (STDERR_DIGITS - 1)


def round_with_stderr(x: float, stderr: float | None) -> float:
    """``x`` to the decimal place of the last of :data:`STDERR_DIGITS` significant digits of
    ``stderr`` (and to no more than :data:`RESULT_DIGITS` digits); ``x`` at
    :data:`RESULT_DIGITS` when the error is not a positive finite number."""
    place = stderr_place(stderr)
    return round_sig(x) if place is None else round_place(x, place)


def _stderr_keys(key: str) -> list[str]:
    """Where ``key``'s standard error is, by the project's naming: ``K`` -> ``K_stderr``;
    with a unit suffix, ``offset_deg`` -> ``offset_stderr_deg`` or ``w_ss_rad_s`` -> ``w_ss_stderr``."""
    keys = [f"{key}_stderr"]
    for i, ch in enumerate(key):
        if ch == "_" and key[i + 1:] in _UNITS:
            keys += [f"{key[:i]}_stderr_{key[i + 1:]}", f"{key[:i]}_stderr"]
    return keys


def _as_float(x: Any) -> float | None:
    """``x`` as a Python float if it is a finite real number (numpy's included), else None."""
    if isinstance(x, bool) or not (isinstance(x, (int, float)) or getattr(x, "ndim", None) == 0):
        return None
    try:
        value = float(x)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def rounded(obj: Any) -> Any:
    """``obj`` as plain data (str keys, lists, Python numbers) with every float at its written
    precision: :data:`RESULT_DIGITS` significant digits; statistics of residuals (keys matching
    :data:`STATISTICS`) at :data:`STDERR_DIGITS`; log-likelihoods (:data:`LIKELIHOODS`) at
    :data:`LIKELIHOOD_DECIMALS`; a value with its standard error beside it (``NAME`` and
    ``NAME_stderr``, or ``values: {NAME}`` and ``stderr: {NAME}``) to that error's last digit.
    NaN and infinity become None (JSON has neither). Rounding twice changes nothing."""
    return _rounded(obj, "value", "", None)


def written_places(obj: Any) -> dict[str, int]:
    """The decimal place (``10**place``) of the last digit :func:`rounded` writes of each float of
    ``obj``, by path (a mapping's keys joined by ``.``, a list's items as ``[i]``): a change of
    one unit there is a value on the other side of a rounding boundary, not a change."""
    places: dict[str, int] = {}
    _rounded(obj, "value", "", places)
    return places


def _kind(key: str, inherited: str) -> str:
    if inherited != "value":
        return inherited
    if STATISTICS.search(key):
        return "statistic"
    return "likelihood" if LIKELIHOODS.search(key) else "value"


def _place(x: float, kind: str, stderr: float | None) -> int:
    """The decimal place of the last digit written of the finite, non-zero ``x``."""
    digits = RESULT_DIGITS
    if kind == "statistic":
        digits = STDERR_DIGITS
    elif kind == "likelihood":
        return max(-LIKELIHOOD_DECIMALS, _lead(x) - (RESULT_DIGITS - 1))
    elif stderr_place(stderr) is not None:
        return max(stderr_place(stderr), _lead(x) - (RESULT_DIGITS - 1))
    return _lead(x) - (digits - 1)


def _round_float(x: float, kind: str, path: str, places: dict | None, stderr: float | None = None) -> float | None:
    if not math.isfinite(x):
        return None
    if x == 0 or kind == "exact":
        return x + 0.0
    place = _place(x, kind, stderr)
    if places is not None:
        places[path] = place
    return round_sig(x, STDERR_DIGITS) if kind == "statistic" else round_place(x, place)


def _rounded(obj: Any, kind: str, path: str, places: dict | None) -> Any:
    if isinstance(obj, bool) or obj is None or isinstance(obj, (int, str)):
        return obj
    if isinstance(obj, float):
        return _round_float(obj, kind, path, places)
    if isinstance(obj, dict):
        errors = obj.get("stderr") if isinstance(obj.get("stderr"), dict) else {}
        out = {}
        for k, v in obj.items():
            key, sub = str(k), _kind(str(k), kind)
            here = f"{path}.{key}" if path else key
            if key == "values" and isinstance(v, dict) and errors and sub == "value":
                out[key] = {str(n): (_round_float(float(x), "value", f"{here}.{n}", places, _as_float(errors.get(n)))
                                     if _is_float(x) else _rounded(x, "value", f"{here}.{n}", places))
                            for n, x in v.items()}
            elif _is_float(v) and sub == "value":
                se = next((_as_float(obj[s]) for s in _stderr_keys(key) if s in obj), None)
                out[key] = _round_float(float(v), "value", here, places, se)
            else:
                out[key] = _rounded(v, sub, here, places)
        return out
    if isinstance(obj, (list, tuple)):
        return [_rounded(v, kind, f"{path}[{i}]", places) for i, v in enumerate(obj)]
    if hasattr(obj, "tolist") and callable(obj.tolist):   # numpy scalars and arrays
        return _rounded(obj.tolist(), kind, path, places)
    if hasattr(obj, "to_dict") and callable(obj.to_dict):  # a typed result: as its file's mapping
        return _rounded(obj.to_dict(), kind, path, places)
    return obj


def _is_float(x: Any) -> bool:
    return isinstance(x, float) or (getattr(x, "ndim", None) == 0 and getattr(x.dtype, "kind", "") == "f")


CSV_FLOAT_FORMAT = f"%.{RESULT_DIGITS}g"
"""A CSV table's numbers, at :data:`RESULT_DIGITS` significant digits (the same rounding as
:func:`round_sig`)."""
