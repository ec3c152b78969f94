"""The LQR on the identified linearisation (pipeline/control/lqr.py, the law in pipeline/control/laws.py):
its design model, its gain against python-control's, its loop against the linear closed loop it
predicts, its refusals, and the same law on the virtual rig through the protocol."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.control.controller import GAIN0, GAIN1, control_vector, gains_of, rate_limit_message
from pipeline.control.lqr import design, torque_chain
from pipeline.model.linear import linearise, zoh
from pipeline.precision import rounded
from pipeline.sim.runner import simulate
from tests.conftest import with_overrides
from tests.model.test_linear import NO_COULOMB, nonlinearity_bound


@pytest.mark.parametrize("model", ["lagrange", "paper"])
def test_through_the_torque_chain_the_reduced_model_is_the_paper_laws_design_model(model):
    """With thdd_hat from the design model, the linearisation seen through allocation, eqs. 2-3 and
    36-37 is ``I_eq thdd = G theta - Cv thd - u`` in either reading (docs/model.md section 5)."""
    prm = with_overrides(f"sim.model={model}", "motor.b=7e-5")
    d = design(prm)
    i_eq = prm.plant.I_eq
    np.testing.assert_allclose(d.A_r, [[0, 1], [prm.plant.G / i_eq, -prm.friction.Cv / i_eq]], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(d.B_r, [[0], [-1 / i_eq]], rtol=1e-12)


def test_with_no_rod_acceleration_estimate_the_design_model_is_the_bare_arm():
    """``control.thdd: zero``: the chain adds no ``J thdd_hat``, the wheels' spin is not compensated and
    the demand acts on ``I_arm`` (lagrange): the design follows the chain the law really runs."""
    prm = with_overrides("control.thdd=zero")
    d = design(prm)
    assert d.B_r[1, 0] == pytest.approx(-1 / prm.plant.I_arm, rel=1e-12)


def test_the_gain_is_python_controls_lqr_and_the_riccati_closed_form():
    """scipy's Riccati solution against ``control.lqr`` (two implementations), and the closed form of
    the angle gain for ``A = [[0, 1], [a, -c]]``, ``B = [0, -b]``: ``k = (a + sqrt(a^2 + b^2 q / r)) / b``."""
    import control as ct

    prm = with_overrides("control.lqr.q_theta_dot=0.5")
    d = design(prm)
    Q, R = np.diag([d.q_theta, d.q_theta_dot]), np.array([[d.r]])
    K, _, poles = ct.lqr(d.A_r, d.B_r, Q, R)
    np.testing.assert_allclose(d.K, K, rtol=1e-9)
    np.testing.assert_allclose(sorted(d.poles, key=np.imag), sorted(poles, key=np.imag), rtol=1e-9)
    a, b = d.A_r[1, 0], -d.B_r[1, 0]
    assert d.gains[0] == pytest.approx((a + math.sqrt(a**2 + b**2 * d.q_theta / d.r)) / b, rel=1e-9)
    assert gains_of(prm, "lqr") == (*d.gains, 0.0, 0.0)
    assert all(z.real < 0 for z in d.poles)


def test_the_design_reports_the_slow_wheel_mode_and_the_sampled_law():
    """On the full linearisation the rod's poles barely move and the wheels leave a slow mode (no encoder
    feeds them back); the sampled law at 500 Hz is stable, and far too slow a rate is refused."""
    d = design(with_overrides())
    fast = sorted(d.poles_full, key=lambda z: z.real)[:2]
    np.testing.assert_allclose(sorted(fast, key=np.imag), sorted(d.poles, key=np.imag), rtol=0.02)
    slow = sorted(d.poles_full, key=lambda z: z.real)[2:]
    assert all(abs(z.real) < 0.01 * abs(d.poles[0].real) for z in slow)
    assert "slow" in d.slow_mode_note() and d.radius_sampled < 1.0
    assert rate_limit_message(with_overrides(), "lqr") is None
    # a period near the rod's time constants (5 Hz: Ts = 0.2 s, past 2 I_eq / k_theta_dot = 0.17 s)
    slow_rate = with_overrides("control.rate_hz=5")
    assert design(slow_rate).radius_sampled >= 1.0
    assert "unstable" in rate_limit_message(slow_rate, "lqr")


def test_the_simulated_lqr_follows_its_linear_closed_loop():
    """The compiled loop (ideal sensing, 500 Hz, volts held between samples) against the sampled linear
    closed loop the design predicts: ``x_{k+1} = (Ad + Bd (Mx + Mu F)) x_k``, the full linearisation.

    Coulomb friction off, PWM unquantised and no clamp reached; what is left is ``sin(theta) -
    theta`` in the plant and in the law's ``thdd_hat`` (the chain's ``G sin``), bounded through the
    closed loop's own response (``tests.model.test_linear.nonlinearity_bound``, the plant's term,
    the larger), and RK4 at 1 ms, far below it.
    """
    prm = with_overrides(*NO_COULOMB, "motor.pwm_quantise=false", "sim.theta0_deg=3", "sim.duration=2")
    res = simulate(prm, "lqr")
    assert np.abs(res.v_alpha).max() < prm.motor.v_max and np.abs(res.v_beta).max() < prm.motor.v_max
    d = design(prm)
    assert res.config["lqr"]["K"] == d.K.tolist()          # the output names the design it ran
    lin = linearise(prm)
    Mx, Mu = torque_chain(prm, lin)
    F = np.zeros((1, 4))
    F[0, :2] = -d.K[0]
    ts, dt = 1 / prm.control.rate_hz, prm.sim.dt
    Ad, Bd = zoh(lin.A, lin.B, ts)
    phi = Ad + Bd @ (Mx + Mu @ F)
    n_sub = round(ts / dt)
    k = np.arange(0, res.t.size, n_sub)
    x = np.array([math.radians(3), 0, 0, 0])
    ref = [x]
    for _ in range(k.size - 1):
        ref.append(phi @ ref[-1])
    ref = np.array(ref)
    err = np.abs(res.theta[k] - ref[:, 0])
    bound = nonlinearity_bound(phi, res.theta[k], prm.plant.G / lin.constants["I_rod"], ts)
    assert np.all(err <= bound + 1e-12)
    # and the law really is the designed one: a gain 2% off moves the angle beyond the bound
    assert np.abs(res.theta[k][:250]).max() > 0.5 * math.radians(3) and err.max() > 0.02 * bound.max()
    F2 = F * 1.02
    off = [x]
    phi2 = Ad + Bd @ (Mx + Mu @ F2)
    for _ in range(k.size - 1):
        off.append(phi2 @ off[-1])
    assert np.abs(res.theta[k] - np.array(off)[:, 0]).max() > bound.max()


def test_the_law_feeds_back_theta_and_theta_dot_with_the_designed_gains(params):
    """One period by hand: ``u = k_theta e + k_theta_dot ed``, no gravity or friction term."""
    from pipeline.control.controller import NCS, controller_reset, controller_update

    c = control_vector(params, "lqr")
    k_theta, k_theta_dot = design(params).gains
    assert (c[GAIN0], c[GAIN1]) == (k_theta, k_theta_dot)
    cs = np.zeros(NCS)
    controller_reset(cs, 0.02)
    *_, u = controller_update(cs, c, 0.02, -0.3, 0.0, 0.0, 0.0)
    assert u == pytest.approx(k_theta * 0.02 + k_theta_dot * -0.3, rel=1e-12)


def test_the_virtual_rig_runs_the_hosts_gains_not_its_own_design(params):
    """The TRIAL carries the host's K (designed on the host's identified linearisation): the Python
    firmware puts those numbers in its law's slots, whatever its own design model would give."""
    from pipeline.rig import protocol as P
    from pipeline.vrig.python_firmware import RigConfig, VirtualFirmware

    frames = []
    fw = VirtualFirmware(RigConfig(), params, lambda b, d: frames.append(b))
    host_gains = (2.5, 0.4, 0.0, 0.0)
    st = fw._cmd_trial(P.LAWS.index("lqr"), 0, 0.5, *host_gains, 3000, 10.0)
    assert st == P.ACK_OK
    assert (fw.ctrl[GAIN0], fw.ctrl[GAIN1]) == host_gains[:2] != design(params).gains
    assert fw._cmd_trial(len(P.LAWS), 0, 0.5, *host_gains, 3000, 10.0) == P.ACK_BAD_VALUE
    assert with_overrides("rig.trial.controller=lqr").rig.trial.controller == "lqr"   # rwp capture trial's default


def test_a_rig_whose_firmware_predates_the_lqr_is_refused_in_one_line(tmp_path):
    """Firmware 0.3.0 knows laws 0-2: the host says so before it writes or sends anything."""
    from pipeline.errors import UserError
    from pipeline.rig import protocol as P
    from pipeline.rig.capture import Request, capture

    hello = P.HelloReply(0, 3, 0, P.PROTOCOL_VERSION, "RWP-01", 500, 10, 0.0184, 512.0, 12.0, 30.0, 500)
    req = Request("trial", 3.0, law="lqr", gains=(1.8, 0.3, 0.0, 0.0))
    with pytest.raises(UserError, match=r"firmware 0\.3\.0 has no lqr law .*0\.3\.1"):
        capture(None, hello, req, tmp_path / "t.csv", {"kind": "hardware"})
    assert not (tmp_path / "t.csv").exists()
    assert P.laws_of((0, 3, 1)) == P.LAWS and "lqr" not in P.laws_of((0, 3, 0))


@pytest.mark.slow
def test_rwp_trial_runs_the_lqr_through_the_protocol_and_names_its_design(tmp_path):
    """``rwp trial --controller lqr`` on the virtual rig: law code 3 over the link, the host's design in
    the summary, and the rod held (the trial runs to its end inside the 30-deg limit)."""
    import json

    from tests import inprocess
    from tests.paths import ROOT

    out = tmp_path / "lqr.json"
    res = inprocess.rwp("trial", "--controller", "lqr", "--repeats", "1", "--duration", "3", "--no-progress",
                        "--raw-dir", tmp_path / "raw", "--processed-dir", tmp_path / "proc", "--out", out,
                        "--set", "control.estimator=kalman_model", cwd=ROOT)
    assert res.returncode == 0, res.stderr
    s = json.loads(out.read_text())
    d = design(with_overrides("control.estimator=kalman_model"))
    # the summary is written at the project's precision (pipeline.precision.rounded), so is the design here
    assert (s["gains"]["k_theta"], s["gains"]["k_theta_dot"]) == tuple(rounded(list(d.gains)))
    assert s["lqr"]["K"] == rounded(d.K.tolist())
    rep = s["repeats"][0]
    assert rep["complete"] and rep["end_reason"] == "END"
