"""Known-truth recovery of friction and rod inertia from simulated drop tests.

Recordings come from the project's simulator with friction and masses that
are not the paper's, sampled at 500 Hz, released off the sample grid, with a
calibration offset; the fit is told the masses only.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from tests.identify import cases
from pipeline.identify.drop_model import free_response, scaled_plant
from pipeline.identify.drop_prep import prepare_drop
from pipeline.identify.friction import fit_friction
from pipeline.identify.fit_recordings import from_frame
from pipeline.sim.synthetic import synth_drop
from pipeline.model.params import Friction, Params, Sim
from pipeline.sim.runner import drop

# (wheels, quantised, pot turns, noise [counts], tolerance on Cv and Cc [relative]).
# Tolerances: 5% where the angle is exact (the fit's error is the RK4 step's), 10% where a
# 3-turn pot's 1.05 deg step and 0.3 counts of noise blur the stick zone's edges (the
# 10-turn pot's 3.5 deg step is held to the same 10%).
CASES = [
    ("free", False, 3.0, 0.0, 0.05),
    ("locked", False, 3.0, 0.0, 0.05),
    ("free", True, 3.0, 0.3, 0.10),
    ("locked", True, 3.0, 0.3, 0.10),
    ("free", True, 10.0, 0.3, 0.10),
]


@functools.cache
def _fitted(wheels: str, quantised: bool, turns: float, noise: float, seed: int = 1, angles=cases.DROP_ANGLES_DEG):
    """The drops of a case and their fit, computed once per test process: several tests read the
    same fit (a fit of three drops is a CPU second or two); none of them changes it."""
    recs = cases.drops(wheels, quantised=quantised, pot_turns=turns, noise_counts=noise, seed=seed, angles=angles)
    return recs, fit_friction(recs, cases.fit_params())


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"{c[0]}-{'adc%gturn' % c[2] if c[1] else 'clean'}")
def case(request):
    wheels, quantised, turns, noise, tol = request.param
    return request.param, _fitted(wheels, quantised, turns, noise)[1]


def test_recovers_viscous_and_coulomb_friction_from_free_swings(case):
    (wheels, quantised, turns, noise, tol), out = case
    assert out["Cv"] == pytest.approx(cases.TRUTH_CV, rel=tol)
    assert out["Cc"] == pytest.approx(cases.TRUTH_CC, rel=tol)


def test_recovers_inertia_within_two_percent(case):
    (wheels, *_), out = case
    assert out["I"] == pytest.approx(cases.truth_inertia(wheels), rel=0.02)


def test_supports_the_true_wheel_hypothesis(case):
    (wheels, *_), out = case
    assert out["wheels"] == wheels


def test_noisy_estimates_lie_within_four_stderr(case):
    (wheels, quantised, *_), out = case
    if not quantised:
        pytest.skip("noise-free: the stderr measures only the model's discretisation")
    for key, true in (("Cv", cases.TRUTH_CV), ("Cc", cases.TRUTH_CC), ("I", cases.truth_inertia(wheels))):
        assert abs(out[key] - true) < 4 * out[f"{key}_stderr"], key


def test_output_has_the_required_fields(case):
    _, out = case
    for key in ("Cv", "Cc", "Cv_stderr", "Cc_stderr", "I", "I_stderr", "wheels", "rmse_deg", "n_samples"):
        assert key in out
    assert out["n_samples"] == sum(d["samples_used"] for d in out["drops"])
    assert all(len(s["sha256"]) == 64 for s in out["sources"])


def test_release_and_offset_are_aligned():
    """Release instants within a sample (2 ms at 500 Hz) and offsets within a tenth of the ADC step."""
    recs, out = _fitted("free", True, 3.0, 0.3)       # the free-adc3turn case's drops and fit
    q_deg = math.degrees(cases.truth_params().sensor.rad_per_count)
    for rec, d in zip(recs, out["drops"]):
        assert d["t_release_s"] == pytest.approx(rec.meta["t_release_s"], abs=2e-3)
        assert d["offset_deg"] == pytest.approx(math.degrees(rec.meta["offset_rad"]), abs=0.1 * q_deg)
        assert d["theta0_deg"] == pytest.approx(rec.meta["theta0_deg"], abs=0.1 * q_deg)


def test_fit_ignores_the_friction_prior():
    """The answer comes from the data: changing params.friction changes nothing."""
    recs, a = _fitted("free", True, 3.0, 0.3, seed=3, angles=(90.0,))
    b = fit_friction(recs, cases.fit_params().replace(friction=Friction(Cv=0.05, Cc=0.0)))
    assert a["Cv"] == b["Cv"] and a["Cc"] == b["Cc"]


def test_initial_guesses_are_data_driven_and_close():
    """Guesses from the period (within 5%) and the decay envelope (within 50%: the linearised
    envelope splits the decay between Cv and Cc only roughly) are a start, not the answer."""
    rec = cases.drops("free", quantised=True, noise_counts=0.3, seed=4, angles=(90.0,))[0]
    w = prepare_drop(rec)
    I = cases.truth_inertia("free")
    assert w.g_over_i == pytest.approx(cases.TRUTH_PLANT.G / I, rel=0.05)
    assert w.cv_over_i == pytest.approx(cases.TRUTH_CV / I, rel=0.5)
    assert w.cc_over_i == pytest.approx(cases.TRUTH_CC / I, rel=0.5)


def test_free_model_fitted_to_locked_data_is_told_apart():
    """Locked-wheel data give the locked inertia (7-8% above free), not a negative Cv (docs/model.md section 3)."""
    _, out = _fitted("locked", True, 3.0, 0.3)         # the locked-adc3turn case's fit
    hyp = out["wheel_hypotheses"]
    assert out["Cv"] > 0
    assert abs(hyp["rel_dev_locked"]) < abs(hyp["rel_dev_free"])


def _model(params: Params, theta0: float, tau: np.ndarray, dt: float) -> np.ndarray:
    pl, fr = params.plant, params.friction
    p = scaled_plant(pl.G / pl.I_arm, fr.Cv / pl.I_arm, fr.Cc / pl.I_arm)
    th, om = np.empty(tau.size), np.empty(tau.size)
    free_response(p, theta0, 0.0, tau, dt, th, om)
    return th


def test_free_response_matches_the_simulator():
    """The fit's model is the simulator's plant: against a 10-us simulator run it is within the
    plain 1-ms simulator's own error, and closer (turning points land on step boundaries)."""
    params = Params()
    tau = np.arange(0, 12, 0.002)
    fine = drop(params.replace(sim=Sim(dt=1e-5)), 90.0, duration=12.0).theta[::200][:tau.size]
    coarse = drop(params, 90.0, duration=12.0).theta[::2][:tau.size]
    model = _model(params, math.pi / 2, tau, 1e-3)
    err_sim = np.abs(coarse - fine).max()
    err_model = np.abs(model - fine).max()
    assert err_model < err_sim
    assert np.abs(model[-1] - fine[-1]) < 1e-5   # comes to rest at the same angle


def test_free_response_is_smooth_in_the_friction():
    """Second differences in Cv/I are far below first differences: no jumps at turning points.

    Plain RK4 across a reversal jumps by up to 2 Cc dt/(6 I) in rate, which made the
    second differences as large as the first (the fit's cost rough at its own stderr)."""
    params = Params()
    tau = np.arange(0, 11, 0.002)
    pl = params.plant
    base = params.friction.Cv
    traj = []
    for cv in base * (1 + np.linspace(-0.02, 0.02, 21)):
        p = params.replace(friction=Friction(Cv=cv, Cc=params.friction.Cc))
        traj.append(_model(p, math.pi / 2, tau, 1e-3))
    T = np.array(traj)
    moving = tau < 9.0   # before the rod sticks (stick instants sit on the ms grid)
    d1 = np.abs(np.diff(T[:, moving], axis=0)).max()
    d2 = np.abs(np.diff(T[:, moving], 2, axis=0)).max()
    assert d2 < 0.01 * d1, (d1, d2, pl.I_arm)


@pytest.mark.parametrize("theta0_deg,t_release_s", [(-90.0, 0.4), (90.0, 0.0)],
                         ids=["falls-to-minus-pi", "recording-starts-at-release"])
def test_other_release_geometries(theta0_deg, t_release_s):
    """The rod falling the other way (rest at -pi) and a recording with no held samples."""
    frame, meta = synth_drop(cases.truth_params(3.0, 0.3), theta0_deg=theta0_deg, duration_s=20.0,
                             t_release_s=t_release_s, offset_rad=0.01, noise_counts=0.3, seed=3)
    out = fit_friction([from_frame(frame, meta, "geom.csv")], cases.fit_params())
    assert out["Cv"] == pytest.approx(cases.TRUTH_CV, rel=0.10)
    assert out["Cc"] == pytest.approx(cases.TRUTH_CC, rel=0.10)
    assert out["I"] == pytest.approx(cases.truth_inertia("free"), rel=0.02)
    assert out["drops"][0]["t_release_s"] == pytest.approx(t_release_s, abs=2e-3)


def test_fewer_than_two_swings_is_refused_and_says_how_many():
    """A drop from 15 deg off hanging through a 10-turn pot (3.5 deg step): after a swing and a
    half the amplitude is within one step of hanging, below the two full swings a fit needs."""
    from pipeline.errors import UserError

    frame, meta = synth_drop(cases.truth_params(10.0, 0.3), theta0_deg=165.0, duration_s=20.0,
                             t_release_s=0.3, offset_rad=0.01, noise_counts=0.3, seed=3)
    with pytest.raises(UserError, match=r"(0|0\.5|1|1\.5) full swings .* at least 2"):
        fit_friction([from_frame(frame, meta, "small.csv")], cases.fit_params())


def test_hypotheses_come_from_the_masses_not_an_identified_inertia():
    import dataclasses

    recs, a = _fitted("free", True, 3.0, 0.3, seed=3, angles=(90.0,))   # told the masses only
    told = cases.fit_params()
    b = fit_friction(recs, told.replace(plant=dataclasses.replace(told.plant, I_arm_fit=0.03)))
    assert a["wheel_hypotheses"] == b["wheel_hypotheses"] and a["I"] == b["I"]


def test_noisy_cases_recover_their_adc_noise(case):
    """The quantised cases' 0.3 counts of noise, estimated from the residual beyond quantisation, within
    0.03 counts (the tolerance of the test below, whose reasoning holds for any of these pots: it
    counts samples, not the sensor's step)."""
    (_, quantised, _, noise, _), out = case
    if not quantised:
        pytest.skip("unquantised and noise-free: no ADC noise to estimate")
    assert out["adc_noise_counts"] == pytest.approx(noise, abs=0.03)


# 0.5 counts takes 18 s of CPU (the most noise, the longest search for it): the slow tier. 0.2 is slow
# too (a CPU second of its own): the quantised cases above hold a non-zero noise (0.3 counts) in the
# default tier, 0 holds the noise-free end
@pytest.mark.parametrize("noise_counts", [0.0, pytest.param(0.2, marks=pytest.mark.slow),
                                          pytest.param(0.5, marks=pytest.mark.slow)])
def test_adc_noise_is_recovered_from_the_residual_beyond_quantisation(noise_counts):
    """Three drops (3-turn pot) with known noise before the ADC: the fit's estimate.

    Tolerance 0.03 counts: the residual's variance from ~15 000 samples,
    correlated over ~10 (the Newey-West lag), has a relative error of about
    sqrt(2/1500) ~ 4%, i.e. 2% on the noise, 0.01 counts at 0.5; three times that.
    """
    out = fit_friction(cases.drops("free", quantised=True, noise_counts=noise_counts), cases.fit_params())
    assert out["adc_noise_counts"] == pytest.approx(noise_counts, abs=0.03)


def test_unquantised_noise_is_measured_over_the_whole_swing():
    """An unquantised angle with 1 count (1.05 deg on a 3-turn 10-bit pot) of white noise.

    Without a sensor step the noise is the only motion threshold: taken as 0,
    every noisy wiggle is a "turning point" and the fit is nonsense. The noise
    estimate (robust spread of third differences) has a relative error of about
    1.5/sqrt(n) ~ 2% over 10 000 samples, plus the swing's own third difference
    (far below); 10% allowed. The fit then lands within 3 stderr of the truth.
    """
    params = cases.truth_params(3.0, 1.0)
    frame, meta = synth_drop(params, theta0_deg=80.0, duration_s=20.0, t_release_s=0.4, offset_rad=0.02,
                             quantised=False, noise_counts=1.0, seed=5)
    rec = from_frame(frame, meta, "unquantised.csv")
    w = prepare_drop(rec)
    count = 2 * math.pi * 3.0 / 1024
    assert w.quantum_rad == 0.0 and w.noise_rad == pytest.approx(count, rel=0.10)
    assert w.start == "release from rest" and w.settled
    out = fit_friction([rec], cases.fit_params(), model="vc")
    assert out["verdict"] == "good", out["verdict_reason"]
    for key, truth in (("Cv", cases.TRUTH_CV), ("Cc", cases.TRUTH_CC), ("I", cases.truth_inertia("free"))):
        assert abs(out[key] - truth) < 3 * out[f"{key}_stderr"], key
