"""The friction fit on real free swings from other rigs (truncated, hand-held starts, a decay to rest).

Three 5-s logs of a rotary inverted pendulum's rod on a 4000-count encoder, read
in place from the shared data folder beside the repository (skipped when it is
absent; never copied in). The logger prints ``counts / 11`` as degrees and a
sample whenever ``millis()`` advances, so the corrected reading is 976.5625 Hz
and ``angle x 11 / (4000/360)``; the authors read 1000 Hz and printed degrees.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.errors import UserError
from pipeline.identify.friction import fit_friction
from pipeline.identify.fit_recordings import from_frame
from pipeline.model.params import IdentifyFriction, Params
from tests.paths import EXTERNAL

RAW = EXTERNAL / "rip_freeswing" / "raw"
RUNS = sorted(RAW.glob("pendulum_free_swing_data_0*.txt")) if RAW.is_dir() else []
pytestmark = pytest.mark.skipif(not RUNS, reason="shared real recordings (../shared/data/external) absent")

CORRECTED = (976.5625, 11 / (4000 / 360))
AUTHORS = (1000.0, 1.0)


def _read(path: Path, rate: float, scale: float, window: tuple[float, float] | None = None):
    """One log as a recording: ``t_s = k / rate``, ``theta_rad = pi + radians(angle * scale)``."""
    angles = np.array([float(s) for s in path.read_text().splitlines()[2:] if s.strip()])
    t = np.arange(angles.size) / rate
    theta = math.pi + np.radians(angles * scale)
    keep = slice(None) if window is None else (t >= window[0]) & (t < window[1])
    frame = pd.DataFrame({"t_s": t[keep], "theta_rad": theta[keep]})
    return from_frame(frame, {"counts_per_rev": 4000 if scale != 1.0 else 360 * 11}, path.stem + ".csv")


@pytest.fixture(scope="module")
def fits():
    return {(p.stem, reading): fit_friction([_read(p, *rd)], Params())
            for p in RUNS[:1] for reading, rd in (("corrected", CORRECTED), ("authors", AUTHORS))}


def test_hand_held_start_is_found_and_the_truncated_log_is_fitted(fits):
    """Run 01's hand lets go only after the first turning point (its first half swing loses
    37 deg, the next 8.5): the fit starts later and uses the 7 swings left."""
    out = fits[(RUNS[0].stem, "corrected")]
    d = out["drops"][0]
    assert d["start"].startswith("turning point")
    assert out["swings_used"] >= 6
    assert out["verdict"] in ("good", "misfit")
    # The periods fix G/I: 114 s^-2 read at 976.6 Hz (an independent scipy fit gives 114.2-114.7).
    assert out["G_over_I"] == pytest.approx(114.4, rel=0.01)
    assert out["rmse_deg"] < 0.5
    # Misfit (13 times the encoder's floor), and no fault named: none of the tested ones explains it.
    assert out["verdict"] == "misfit" and out["faults"] == [] and "each tested" in out["verdict_reason"]


def test_the_sample_rate_scales_g_over_i_by_its_square(fits):
    """Time read 2.4% faster: every frequency squared scales by (1000/976.5625)^2 = 1.0486.
    The printed angle, 1.0101 x the true one, adds the pendulum's amplitude correction: the
    period grows as 1 + A^2/16, so G/I by about 2 x 0.0101 x A^2/8, at most 0.73% at the
    largest swing used (98 deg), at least 0."""
    a = fits[(RUNS[0].stem, "authors")]["G_over_I"]
    c = fits[(RUNS[0].stem, "corrected")]["G_over_I"]
    time_only = (1000 / 976.5625) ** 2
    largest = math.radians(98.0)
    assert time_only <= a / c <= time_only * (1 + 2 * 0.0101 * largest**2 / 8)


@pytest.mark.slow
def test_sliding_windows_are_never_refused_while_they_hold_two_swings():
    """3-s windows of run 03 stepped by 0.25 s: every one holds over two swings and is fitted
    (a verdict, no refusal); the verdict may say misfit, but nothing flips to unusable."""
    path = next(p for p in RUNS if p.stem.endswith("03"))
    verdicts = []
    for start in np.arange(0.0, 2.01, 0.25):
        out = fit_friction([_read(path, *CORRECTED, window=(start, start + 3.0))], Params())
        verdicts.append(out["verdict"])
        assert out["swings_used"] >= 2
        assert out["G_over_I"] == pytest.approx(114.4, rel=0.02)
    assert set(verdicts) <= {"good", "misfit"}


def test_a_window_under_two_swings_is_refused():
    path = RUNS[0]
    with pytest.raises(UserError, match="full swings"):
        fit_friction([_read(path, *CORRECTED, window=(1.0, 1.8))], Params())


GALILEO = EXTERNAL / "galileo_pendulum" / "raw" / "galileo_2024-07-19_15-25-54.csv"
# The rod (M = 0.11544 kg, L = 0.687 m, pivot at one end), given directly: G/I = 3 g / (2 L), I = M L^2 / 3.
ROD = dataclasses.replace(IdentifyFriction(), pendulum_G_over_I=3 * 9.81 / (2 * 0.687),
                          pendulum_I=0.11544 * 0.687**2 / 3)


def _galileo(from_s: float | None = None):
    """The 88-s decay to rest (50 Hz, printed at 0.1 deg, 0 = hanging), whole or from the first turning
    point after ``from_s`` with time shifted to 0 (the shared converter's --from-turn-after)."""
    raw = pd.read_csv(GALILEO)
    t, a = raw["Time"].to_numpy(float), raw["Angle"].to_numpy(float)
    if from_s is not None:
        k = next(k for k in range(1, a.size - 1) if t[k] >= from_s and abs(a[k]) > 1.0 and
                 ((a[k] >= a[k - 1] and a[k] > a[k + 1]) or (a[k] <= a[k - 1] and a[k] < a[k + 1])))
        t, a = t[k:] - t[k], a[k:]
    frame = pd.DataFrame({"t_s": t, "theta_rad": math.pi + np.radians(a)})
    return from_frame(frame, {"rad_per_count": math.radians(0.1)}, f"galileo_from{from_s}.csv")


def test_a_tail_of_the_galileo_decay_is_fitted_to_its_optimum_and_judged_good():
    """From 60 s: before, the fit stopped on xtol at 0.123 deg and blamed the data (misfit); plain scipy
    from its stop went on to 0.118-0.120 deg. Now the fit reaches the optimum itself (0.1181 deg, vc)
    and says good. (From 40 s: 0.152 then, 0.1135 now; the slow tier.)"""
    out = fit_friction([_galileo(60.0)], Params(), ROD)
    assert out["model"] == "vc" and out["verdict"] == "good", out["verdict_reason"]
    assert out["rmse_deg"] == pytest.approx(0.1181, abs=0.0005)
    assert out["solver"]["converged"]
    assert out["G_over_I"] == pytest.approx(ROD.pendulum_G_over_I, rel=0.005)    # within 0.5% of 3g/2L


@pytest.mark.slow
@pytest.mark.parametrize("from_s,model,verdict,rms", [(None, "vcq", "misfit", 0.1363), (20.0, "vcq", "good", 0.1017),
                                                      (40.0, "vc", "good", 0.1135)])
def test_the_galileo_windows_reach_their_optimum(from_s, model, verdict, rms):
    out = fit_friction([_galileo(from_s)], Params(), ROD)
    assert (out["model"], out["verdict"]) == (model, verdict), out["verdict_reason"]
    assert out["rmse_deg"] == pytest.approx(rms, abs=0.0005)
    if verdict == "misfit":
        assert "structured" in out["verdict_reason"] and out["faults"] == []   # no fault named that is not there
