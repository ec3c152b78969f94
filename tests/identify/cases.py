"""Known-truth recordings for the identification tests (not the paper's parameters).

The truth differs from the paper in friction and in the masses (so ``G`` and
the inertias differ too); the fit is told the masses, never the friction.
"""

from __future__ import annotations

import dataclasses
import math

from pipeline.identify.fit_recordings import from_frame
from pipeline.sim.synthetic import synth_drop, synth_step
from pipeline.model.params import Friction, Params, Plant, Sensor

TRUTH_CV = 0.0045      # N m s/rad (paper 0.0031)
TRUTH_CC = 0.0070      # N m (paper 0.011)
TRUTH_PLANT = Plant(m1=0.23, mp=0.18)
DROP_ANGLES_DEG = (90.0, 70.0, 110.0)


def truth_params(pot_turns: float = 3.0, noise_counts: float = 0.0) -> Params:
    """The truth, with the angle sensor of the case."""
    return Params().replace(plant=TRUTH_PLANT, friction=Friction(Cv=TRUTH_CV, Cc=TRUTH_CC),
                            sensor=Sensor(pot_turns=pot_turns, noise_counts=noise_counts))


def fit_params() -> Params:
    """What the fit is told: the truth's masses, the paper's friction (a prior it must not use)."""
    return Params().replace(plant=TRUTH_PLANT)


def truth_inertia(wheels: str) -> float:
    return TRUTH_PLANT.I_eq if wheels == "locked" else TRUTH_PLANT.I_arm


def drops(wheels: str, *, quantised: bool, pot_turns: float = 3.0, noise_counts: float = 0.0,
          seed: int = 0, angles=DROP_ANGLES_DEG, duration_s: float = 25.0):
    """Drop recordings at 500 Hz with unaligned releases and a calibration offset."""
    params = truth_params(pot_turns, noise_counts)
    recs = []
    for i, th0 in enumerate(angles):
        frame, meta = synth_drop(params, theta0_deg=th0, duration_s=duration_s, wheels=wheels,
                                 t_release_s=0.3 + 0.1371 * i, offset_rad=math.radians(0.3 * (i + 1)),
                                 quantised=quantised, noise_counts=noise_counts, seed=seed * 100 + i)
        recs.append(from_frame(frame, meta, f"drop_{wheels}_{i + 1}.csv"))
    return recs


MOTOR_TRUTH = dict(Ra=1.3, b=5.0e-5)


def motor_truth_params() -> Params:
    p = Params()
    return p.replace(motor=dataclasses.replace(p.motor, **MOTOR_TRUTH))


def steps(wheel: int, *, volts=(6.0, 9.0), noise_rad_s: float = 2.0, dead_time_s: float = 0.03, seed: int = 0):
    """Steps at 100 Hz lasting over 5 time constants (wheel 1's is about 11 s, wheel 2's 7 s)."""
    params = motor_truth_params()
    recs, metas = [], []
    for i, v in enumerate(volts):
        frame, meta = synth_step(params, wheel=wheel, volts=v, dead_time_s=dead_time_s,
                                 noise_rad_s=noise_rad_s, seed=seed * 10 + i,
                                 duration_s=60.0 if wheel == 1 else 40.0)
        recs.append(from_frame(frame, meta, f"step_w{wheel}_{i + 1}.csv"))
        metas.append(meta)
    return recs, metas[0]["truth"]


ENCODER_COUNTS = 4000      # the rigs of the faults: a 1000-line encoder, 0.09 deg a count


def encoder_drop(name: str = "encoder_drop.csv", *, theta0_deg: float = 110.0, duration_s: float = 25.0,
                 seed: int = 3, **faults):
    """One 25-s decay to rest from 110 deg on a 4000-count encoder (0.3 counts of noise), at 500 Hz,
    with any of :func:`pipeline.sim.synthetic.synth_drop`'s faults injected."""
    kw = dict(theta0_deg=theta0_deg, duration_s=duration_s, t_release_s=0.5, offset_rad=math.radians(0.3),
              seed=seed, counts_per_rev=ENCODER_COUNTS)
    kw.update(faults)
    frame, meta = synth_drop(truth_params(noise_counts=0.3), **kw)
    return from_frame(frame, meta, name)
