"""The friction fit's uncertainty: the estimate sits in the data's basin and the stderr is not shrunk.

Known truth both ways: a linear least-squares problem with independent errors,
where the clustered covariance has an exact expectation, and a free decay to
rest simulated by the project's plant and read through the potentiometer.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.identify.drop_stats import _cr2_residual
from pipeline.identify.friction import fit_friction
from pipeline.identify.fit_recordings import from_frame
from pipeline.sim.synthetic import synth_drop
from pipeline.model.params import Friction, Params, Plant, Sensor


def test_cr2_clustered_meat_is_unbiased_for_independent_errors():
    """E[J_c' r~_c r~_c' J_c] summed over clusters is sigma^2 J'J when errors are iid.

    Few clusters for the parameters (5 of 8 samples, 3 parameters): the fitted
    residual is shrunk by I - H, and the uncorrected meat is low by about the
    leverage share (3/5 here). 4000 draws: the Monte Carlo error of the mean
    meat's diagonal is about 2.5%, so 8% bounds it.
    """
    rng = np.random.default_rng(7)
    n, p, k = 40, 3, 5
    J = rng.standard_normal((n, p))
    A = np.linalg.inv(J.T @ J)
    H = J @ A @ J.T
    edges = np.linspace(0, n, k + 1).astype(int)
    meat_cr2 = np.zeros((p, p))
    meat_raw = np.zeros((p, p))
    draws = 4000
    for _ in range(draws):
        r = (np.eye(n) - H) @ rng.standard_normal(n)    # fitted residual, sigma = 1
        for a, b in zip(edges[:-1], edges[1:]):
            s_c = J[a:b].T @ _cr2_residual(J[a:b], A, r[a:b])
            meat_cr2 += np.outer(s_c, s_c) / draws
            s_raw = J[a:b].T @ r[a:b]
            meat_raw += np.outer(s_raw, s_raw) / draws
    want = np.diag(J.T @ J)
    assert np.all(np.abs(np.diag(meat_cr2) / want - 1) < 0.08), np.diag(meat_cr2) / want
    assert np.all(np.diag(meat_raw) / want < 0.85)       # what CR2 corrects: the raw meat is shrunk


@pytest.mark.slow
def test_decay_to_rest_is_fitted_in_the_stick_basin_of_the_data():
    """A 25-s potentiometer decay to rest whose decrement start lies one stick basin off.

    From the decrements the local fit stuck the model one half swing later than
    the data and stayed there: Cc 8% low, Cv 8% high, 7-18 stderr off, at a
    higher cost than the truth's. The fit must land within 2 stderr of the
    truth, and within 2% (a few stderr of this recording's ~0.5% Cc).
    """
    plant = Plant(m1=0.23, mp=0.18)
    truth = Params().replace(plant=plant, friction=Friction(Cv=0.0045, Cc=0.0070, Cq=0.0),
                             sensor=Sensor(pot_turns=3.0, noise_counts=0.0))
    frame, meta = synth_drop(truth, rate_hz=500.0, t_release_s=0.40752, offset_rad=-0.0010961,
                             noise_counts=0.5, noise_corr_s=0.02, seed=305, duration_s=25.0,
                             theta0_deg=98.4436)
    out = fit_friction([from_frame(frame, meta, "decay.csv")], Params().replace(plant=plant), model="vc")
    for key, want in (("Cv", 0.0045), ("Cc", 0.0070), ("I", plant.I_arm)):
        assert abs(out[key] - want) <= 2 * out[f"{key}_stderr"], (key, out[key], out[f"{key}_stderr"])
        assert abs(out[key] / want - 1) < 0.02, (key, out[key])
    assert "stick" in out["solver"]["start"]


def test_candidates_are_compared_on_the_same_samples_and_noise_model():
    """Drag in the data (Cq): both candidates' evidence sits in the output, counted alike.

    Same samples and one effective sample count for both, so the BIC difference is
    ``n_eff ln(RSS_vcq / RSS_vc) + ln(n_eff)`` (one parameter more), recomputed here from
    the output's own RMS; vcq, which nests vc, cannot fit worse.
    """
    from tests.identify import cases

    truth = cases.truth_params(noise_counts=0.3).replace(friction=Friction(Cv=0.002, Cc=0.004, Cq=0.004))
    frame, meta = synth_drop(truth, theta0_deg=110.0, duration_s=25.0, t_release_s=0.5, seed=4,
                             counts_per_rev=4000)
    out = fit_friction([from_frame(frame, meta, "drag.csv")], cases.fit_params())
    cmp = out["comparison"]
    vc, vcq = cmp["candidates"]["vc"], cmp["candidates"]["vcq"]
    assert cmp["samples"] == out["n_samples"] and vcq["rmse_deg"] <= vc["rmse_deg"]
    n_eff = cmp["n_eff"]
    want = n_eff * math.log((vcq["rmse_deg"] / vc["rmse_deg"]) ** 2) + math.log(n_eff)
    assert cmp["delta_bic_vcq_minus_vc"] == pytest.approx(want, rel=1e-9)
    assert {c["n_eff"] for c in out["candidates"]} == {n_eff}
    assert cmp["chosen"] == out["model"] == "vcq" and "same" in out["choice"]
    assert {"pattern_p", "pattern_structured", "bic", "rmse_deg"} <= set(vc) and vc["pattern_p"] <= 1


def test_the_optimisers_own_uncertainty_counts_only_where_the_stop_is_short():
    """At the optimum it is 0; at a stop half a standard error short along Cv/I (as a solver that gave
    up would leave) it is that distance, the Gauss-Newton step still left."""
    import dataclasses as dc

    from pipeline.identify import drop_stats as ds
    from pipeline.identify import lsq
    from pipeline.identify.drop_fit import fit_candidate
    from pipeline.identify.drop_prep import prepare_drop
    from pipeline.model.params import IdentifyFriction
    from tests.identify import cases

    w = prepare_drop(cases.encoder_drop("tail.csv", start_s=6.0))
    fit = fit_candidate([w], "vc", IdentifyFriction(), {}, "tail")
    cov = ds.covariance(fit, 0.05)["hac"]
    assert not np.any(ds.optimiser_spread(fit, cov))
    se = math.sqrt(cov[1, 1])
    x = fit.x.copy()
    x[1] += 0.5 * se
    short = lsq.Solution(x=x, fun=fit.prob.residuals(x), jac=fit.prob.jacobian(x), active=fit.sol.active,
                         nfev=0, njev=0, message="gave up", gap=math.inf, ok=True)
    spread = ds.optimiser_spread(dc.replace(fit, sol=short, tried=[]), cov)
    assert spread[1] == pytest.approx(0.5 * se, rel=0.1)       # the step back, to the curvature's 10%
