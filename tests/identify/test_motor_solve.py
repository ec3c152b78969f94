"""The step fit's optimum to far below the digits written, and the tachometer's mean without cancellation.

The virtual rig's speed sensor is a 16-pulse tachometer: each reading is the mean speed
over a pulse interval of a millisecond or two, the difference of the speed's integral
at its two ends over that interval. Taken plainly, late in a 40-s step that difference
loses eight digits (the integral is thousands of radians), the cost's rounding noise is
1e-10 rad/s, and the solver's stop wanders with it in the 7th digit of Ra from one
machine's libm to another's. The closed form keeps it at rounding.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pipeline.identify.motor_models import predict
from pipeline.identify.motor_prep import prepare_step
from pipeline.identify.motor_solve import fit_steps
from pipeline.identify.fit_recordings import from_frame
from pipeline.sim.synthetic_steps import MotorTruth, synth_motor_step


def test_the_pulse_mean_late_in_a_step_is_exact_to_rounding():
    """Against the same mean in 80-bit arithmetic: w_inf - A tau e^{-u/tau} (e^{T/tau} - 1) / T."""
    u = np.array([5.0, 20.0, 39.9])
    T = np.array([1.3e-3, 1.3e-3, 1.3e-3])
    w0, A, tau = 0.0, 300.0, 6.0
    got = predict("first", u, w0, A, tau, 0.0, T)
    ul, Tl = u.astype(np.longdouble), T.astype(np.longdouble)
    want = (np.longdouble(w0 + A) - np.longdouble(A) * np.longdouble(tau) * np.exp(-ul / np.longdouble(tau))
            * np.expm1(Tl / np.longdouble(tau)) / Tl)
    assert np.all(np.abs(got - want.astype(float)) <= 1e-12 * (w0 + A))


def test_the_fit_does_not_depend_on_its_start_beyond_the_12th_digit():
    truth = MotorTruth(Ra=1.2, b=6.0e-5)
    frame, meta = synth_motor_step(truth, volts=6.0, rate_hz=100.0, duration_s=40.0, sensor="tach", ppr=16,
                                   noise_rad_s=0.0, seed=1)
    s = prepare_step(from_frame(frame, meta, "tach.csv"))
    assert s.step_rad is not None                                  # read as a tachometer
    base = fit_steps([s], "first")
    assert base.converged
    for f in (0.7, 1.4):
        other = fit_steps([dataclasses.replace(s, K=s.K * f, tau=s.tau / f)], "first")
        assert np.all(np.abs(other.x[:2] - base.x[:2]) <= 1e-12 * np.abs(base.x[:2])), f
