"""The parameter schema: every section of ``params.yaml``, typed and validated in one place.

Each section maps to one frozen (pydantic) dataclass below; its fields carry
their types, defaults and bounds, so a negative mass, a string where a number
belongs or a key that does not exist fails with one line naming the file and
the dotted key (``params.yaml: control.smc.eta = 'x': must be a number``).
Derived quantities (docs/model.md section 1) are properties, never stored twice.

The defaults here are the package's (``pipeline/defaults.yaml`` and the
project's ``params.yaml`` hold the same values; a test checks they agree).
Values change only through :func:`with_values` (dotted key -> typed value),
the one override function every command uses (``pipeline.stages.common.compose_params``).
Numbers are read in every YAML 1.2 / JSON form (``1e-08`` too, :mod:`pipeline.yamlio`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import field
from pathlib import Path
from typing import (Annotated, Any, Literal, Mapping, Optional, TypeVar, Union, cast, dataclass_transform, get_args,
                    get_origin)

import yaml
from pydantic import ConfigDict, Field, Strict, TypeAdapter, ValidationError
from pydantic.dataclasses import dataclass as _pydantic_dataclass

from pipeline import yamlio
from pipeline.errors import UserError

PAPER_LAWS = ("pd", "smc", "pid")           # the paper's three laws (the ones `rwp tune` retunes)
CONTROLLERS = PAPER_LAWS + ("lqr",)         # and ours: an LQR on the identified linearisation
ALLOCATIONS = ("equal_torque", "equal_accel", "weighted", "wheel1", "wheel2")
MODELS = ("lagrange", "paper")
SENSINGS = ("ideal", "adc")
THDD_SOURCES = ("model", "estimate", "zero")
ESTIMATORS = ("fd", "kalman", "kalman_model")
VOLTAGE_LAWS = ("firmware", "full")
Engine = Literal["python", "firmware"]     # the virtual rig's firmware: the Python model or the compiled one
ENGINES: tuple[str, ...] = get_args(Engine)

# field types: strict (a string is never a number, a bool never an integer), finite
Num = Annotated[float, Strict()]
Pos = Annotated[float, Strict(), Field(gt=0)]
NonNeg = Annotated[float, Strict(), Field(ge=0)]
Fraction = Annotated[float, Strict(), Field(ge=0, le=1)]
Int = Annotated[int, Strict()]
PosInt = Annotated[int, Strict(), Field(ge=1)]
Byte = Annotated[int, Strict(), Field(ge=1, le=255)]
Bool = Annotated[bool, Strict()]
Str = Annotated[str, Strict()]

_CONFIG = ConfigDict(extra="forbid", allow_inf_nan=False)


_Section = TypeVar("_Section")


@dataclass_transform(frozen_default=True, field_specifiers=(field, Field))
def section(cls: type[_Section]) -> type[_Section]:
    """A frozen, validated dataclass: one section (or sub-section) of ``params.yaml``."""
    return cast("type[_Section]", _pydantic_dataclass(frozen=True, config=_CONFIG)(cls))


# --------------------------------------------------------------------------- the model

@section
class Plant:
    """Geometry and masses of the rod and wheels (docs/model.md section 1)."""

    m1: Pos = 0.21
    r1: Pos = 0.11
    m2: Pos = 0.13
    r2: Pos = 0.10
    mp: Pos = 0.16
    l: Pos = 0.5  # noqa: E741 (the paper's symbol)
    g: Pos = 9.81
    I_arm_fit: NonNeg = 0.0  # identified I_arm [kg m^2] (drop-test fit); 0 = from the masses

    @property
    def J1(self) -> float:
        """Spin inertia of wheel 1, ``m1 r1^2 / 2`` [kg m^2] (paper ``I^A_zw1``)."""
        return self.m1 * self.r1**2 / 2

    @property
    def J2(self) -> float:
        """Spin inertia of wheel 2, ``m2 r2^2 / 2`` [kg m^2] (paper ``I^B_zw2``)."""
        return self.m2 * self.r2**2 / 2

    @property
    def I_eq(self) -> float:
        """Rod and both wheels about the pivot [kg m^2] (paper ``I^O_zeq``, eq. 1).

        From the masses, or ``I_arm_fit + J1 + J2`` when the drop-test fit supplied ``I_arm``.
        """
        if self.I_arm_fit > 0:
            return self.I_arm_fit + self.J1 + self.J2
        return (self.mp * self.l**2 / 12 + (self.m1 * self.r1**2 + self.m2 * self.r2**2) / 2
                + (self.m1 + self.m2) * self.l**2 / 4)

    @property
    def I_arm(self) -> float:
        """Rod plus wheel masses, wheels' spin excluded: ``I_eq - J1 - J2`` [kg m^2]."""
        return self.I_eq - self.J1 - self.J2

    @property
    def Io1(self) -> float:
        """Wheel 1 about the pivot, ``J1 + m1 l^2/4`` (paper ``I^O_zw1``)."""
        return self.J1 + self.m1 * self.l**2 / 4

    @property
    def Io2(self) -> float:
        """Wheel 2 about the pivot, ``J2 + m2 l^2/4`` (paper ``I^O_zw2``)."""
        return self.J2 + self.m2 * self.l**2 / 4

    @property
    def G(self) -> float:
        """Gravity torque amplitude ``(m1 - m2) g l / 2`` [N m]."""
        return (self.m1 - self.m2) * self.g * self.l / 2

    def wheel_inertias(self, model: str) -> tuple[float, float]:
        """``(c1, c2)``: what eq. 1 multiplies the wheels' accelerations by [kg m^2].

        ``(J1, J2)`` in the ``lagrange`` model, ``(Io1, Io2)`` in the ``paper`` reading
        (eq. 1 as printed; docs/model.md section 2.2).
        """
        if model == "lagrange":
            return self.J1, self.J2
        if model == "paper":
            return self.Io1, self.Io2
        raise ValueError(f"unknown model {model!r}")

    def rod_constants(self, model: str) -> tuple[float, float, float]:
        """``(I_rod, k1, k2)`` of ``I_rod thdd = G sin - T_fr - k1 T1 - k2 T2`` (docs/model.md section 2.3).

        ``(I_arm, 1, 1)`` in the ``lagrange`` model, ``(m_p l^2/12, Io1/J1, Io2/J2)`` in the
        ``paper`` reading.
        """
        if model == "lagrange":
            return self.I_arm, 1.0, 1.0
        if model == "paper":
            return self.mp * self.l**2 / 12, self.Io1 / self.J1, self.Io2 / self.J2
        raise ValueError(f"unknown model {model!r}")


@section
class Friction:
    """Pivot friction ``T_fr = sgn(thd) (Cv |thd| + Cq thd^2 + Cc)`` (paper eq. 8 plus drag).

    ``Cq`` [N m s^2/rad^2] is aerodynamic drag growing with the square of the
    speed (docs/model.md section 3); the paper has none (0).
    """

    Cv: NonNeg = 0.0031
    Cc: NonNeg = 0.011
    Cq: NonNeg = 0.0


@section
class Motor:
    """DC motor and drive (paper eqs. 4-7, docs/model.md section 4); both motors alike."""

    Ra: Pos = 1.06
    Kt: Pos = 0.0063
    Kv: Pos = 0.0063
    b: NonNeg = 0.0
    v_max: Pos = 12.0
    pwm_max: PosInt = 255
    pwm_quantise: Bool = True
    no_load_rpm: Pos = 18200.0
    v_rated: Pos = 12.0
    K: Pos = 54.62
    tau: Pos = 5.88

    @property
    def stall_torque(self) -> float:
        """Torque at ``v_max`` and standstill, ``Kt v_max / Ra`` [N m]."""
        return self.Kt * self.v_max / self.Ra


@section
class Sensor:
    """Multi-turn potentiometer on the ADC (docs/model.md section 7)."""

    adc_bits: Annotated[int, Strict(), Field(ge=4, le=24)] = 10
    pot_turns: Pos = 3.0
    upright_counts: Num = 512.0
    noise_counts: NonNeg = 0.0

    def __post_init__(self) -> None:
        if not 0 <= self.upright_counts <= 2**self.adc_bits - 1:
            raise ValueError(f"sensor.upright_counts = {self.upright_counts!r}: "
                             f"must lie on the ADC's range 0..{2**self.adc_bits - 1}")

    @property
    def rad_per_count(self) -> float:
        """ADC step in rod angle [rad]: the pot's travel over the ADC's codes (:func:`pot_rad_per_count`)."""
        return pot_rad_per_count(self.pot_turns, self.adc_bits)


def pot_rad_per_count(pot_turns: float, adc_bits: float) -> float:
    """Rod angle per ADC code [rad] of a ``pot_turns``-turn pot on an ``adc_bits``-bit ADC: ``2 pi turns / 2^bits``.

    The one formula, for the schema's sensor and for a recording's sidecar alike.
    """
    codes: float = 2.0**adc_bits      # float ** float is typed Any (a negative base would be complex)
    return 2 * math.pi * pot_turns / codes


@section
class PDGains:
    """Nonlinear PD (paper eq. 15)."""

    kp: Pos = 15.0
    kd: Pos = 15.0


@section
class SMCGains:
    """Sliding mode with boundary layer (paper eqs. 21-35)."""

    eta: Pos = 10.0
    gamma: Pos = 2.0
    delta: Pos = 0.1


@section
class PIDGains:
    """PID baseline of the paper's ref. [13], optional gravity/friction feed-forward."""

    kp: Pos = 30.0
    ki: NonNeg = 1.0
    kd: NonNeg = 2.0
    feedforward: Bool = False
    integ_max: Pos = 1.0


@section
class LQRWeights:
    """Weights of the LQR on the identified linearisation (docs/model.md section 12).

    ``K`` minimises ``int (q_theta theta^2 + q_theta_dot thd^2 + r u^2) dt`` on the reduced
    model (rod angle and rate; input the wheel demand ``u`` [N m]). Design choices, not fitted.
    """

    q_theta: Pos = 131.3        # [1/rad^2]
    q_theta_dot: NonNeg = 0.0   # [s^2/rad^2]
    r: Pos = 49.15              # [1/(N m)^2]


@section
class Rest:
    """Rest inside the upright code: motors off where Coulomb friction holds the rod.

    Inside the upright code gravity's torque (at most ``G sin(q/2)``) is far below
    Coulomb friction, so a rod that stops there stays with the motors off. The law
    rests (0 V) once the ADC reads the upright code for ``enter_periods`` periods
    and the rate estimate is below ``max_rate``; it drives again only after
    ``exit_periods`` periods outside that code (ADC noise flickering a code edge
    is not a move), or at once two codes away. To rest away from the code's edges
    (where the ADC's noise reads the next code), resting also needs the law's angle
    (the estimator's, finer than a code) within ``max_offset_counts`` of the code's
    centre, and a rest ends when more than ``flicker_max`` of a block of
    ``flicker_periods`` readings fall outside the code. Off reproduces the paper's laws.
    """

    enabled: Bool = False
    enter_periods: Byte = 1
    exit_periods: Byte = 5
    max_rate: NonNeg = 0.05
    max_offset_counts: NonNeg = 0.4
    flicker_periods: Byte = 250
    flicker_max: Annotated[int, Strict(), Field(ge=0, le=255)] = 15


@section
class Control:
    """What the firmware does each control period (docs/model.md sections 5-7)."""

    rate_hz: Pos = 500.0
    thdd: Literal["model", "estimate", "zero"] = "model"
    estimator: Literal["fd", "kalman", "kalman_model"] = "fd"
    fd_cutoff_hz: NonNeg = 0.0
    allocation: Literal["equal_torque", "equal_accel", "weighted", "wheel1", "wheel2"] = "equal_torque"
    weight: Fraction = 0.5
    voltage_law: Literal["firmware", "full"] = "firmware"
    pd: PDGains = field(default_factory=PDGains)
    smc: SMCGains = field(default_factory=SMCGains)
    pid: PIDGains = field(default_factory=PIDGains)
    lqr: LQRWeights = field(default_factory=LQRWeights)
    rest: Rest = field(default_factory=Rest)

    @property
    def period_s(self) -> float:
        """The control period ``Ts = 1 / rate_hz`` [s]."""
        return 1.0 / self.rate_hz

    @property
    def fd_lowpass_a(self) -> float:
        """Coefficient ``a`` of the fd estimator's low-pass ``thd += a (fd - thd)`` (1: raw differences).

        The first-order hold of a pole at ``fd_cutoff_hz``: ``a = 1 - exp(-2 pi f_c Ts)``
        (docs/model.md section 7.2); the firmware's ``lp_a`` (PROTOCOL.md, TRIAL v2).
        """
        if self.fd_cutoff_hz <= 0:
            return 1.0
        return 1.0 - math.exp(-2 * math.pi * self.fd_cutoff_hz * self.period_s)


@section
class Sim:
    """The simulation run: model reading, sensing, integration, initial state."""

    model: Literal["lagrange", "paper"] = "lagrange"
    sensing: Literal["ideal", "adc"] = "ideal"
    dt: Pos = 0.001
    duration: Pos = 10.0
    theta0_deg: Num = 5.0
    settle_band_deg: Pos = 1.0
    fall_limit_deg: Pos = 90.0
    seed: Int = 1
    recovery_s: NonNeg = 5.0     # the after-recovery metrics count from here [s]

    def __post_init__(self) -> None:
        if abs(self.theta0_deg) >= self.fall_limit_deg:
            raise ValueError(f"sim.theta0_deg = {self.theta0_deg!r}: must be finite and inside "
                             f"sim.fall_limit_deg = {self.fall_limit_deg}")
        if self.duration / self.dt > 5e7:
            raise ValueError(f"sim.duration / sim.dt = {self.duration / self.dt:.3g} steps: too many")


@section
class Estimate:
    """Angle estimators (pipeline/estimate/): noise intensities and the loop's update rule.

    The intensities are tuned by maximum likelihood on the innovations of a
    recording (``rwp estimate tune``); the measurement noise comes from the
    sensor section. ``deadzone``, ``edge_var_ratio`` and ``law_uses_estimate``
    shape the fixed-gain form the controller runs (pipeline/estimate/loop.py).
    """

    jerk_psd: Pos = 29.0            # kinematic filter: white jerk [rad^2/s^5]
    bias_psd: Pos = 1.0             # model-aided: random-walk disturbance acceleration [rad^2/s^5]
    accel_psd: NonNeg = 0.031       # model-aided: white acceleration on thd [rad^2/s^3]
    deadzone: Bool = True           # loop: correct only by how far the prediction leaves the code's cell
    edge_var_ratio: Pos = 0.1       # loop: measurement variance of that update over q^2/12
    law_uses_estimate: Bool = True  # loop: the law sees the estimator's angle, not the ADC's
    friction_in_prediction: Bool = True  # loop, model-aided: Karnopp friction (eq. 8) in the prediction


# --------------------------------------------------------------------------- the stages' settings

@section
class TuneWeights:
    """Weights of the robust cost (pipeline/tune/robust.py)."""

    itae_mean: NonNeg = 1.0
    itae_tail: NonNeg = 1.0      # CVaR: the mean of the worst 10 % of the draws' ITAE
    rms_v: NonNeg = 0.1
    fall: NonNeg = 1000.0
    fall_itae: NonNeg = 500.0
    chatter: NonNeg = 1000.0
    sat_tol: NonNeg = 0.02
    rms_v_after_recovery: NonNeg = 10.0
    relay_switches_per_s: NonNeg = 0.5
    upright_miss: NonNeg = 20.0
    iae_2s: NonNeg = 20.0


@section
class TunePrior:
    """1-sigma relative uncertainty of the model when no identification is given."""

    Cv_rel: NonNeg = 0.10
    Cc_rel: NonNeg = 0.10
    inertia_rel: NonNeg = 0.02
    torque_rel: NonNeg = 0.05


@section
class TuneValidation:
    """The draws a tuning's answer is settled and its cost reported on (``tune.validation``)."""

    draws: PosInt = 256          # in all: replicates x a scrambled Sobol' sequence each
    replicates: PosInt = 8       # independent scrambles: the cost's standard error from their spread
    seed: Int = 7919             # the validation draws' and the global search's seed (not tune.seed)
    search_replicates: PosInt = 1  # the global search runs on the first replicates
    shortlist: PosInt = 6        # the global search's best grid nodes validated


@section
class Tune:
    """Robust retuning (``rwp tune``)."""

    estimator: Literal["fd", "kalman", "kalman_model"] = "kalman_model"
    draws: PosInt = 16           # the check search's draws (seeded by seed)
    seed: Int = 1                # the check search's seed: the answer does not depend on it
    budget: PosInt = 8           # generations of the global search (the check: half as many)
    popsize: PosInt = 4          # population = popsize x the tuned dimensions
    validation: TuneValidation = field(default_factory=TuneValidation)
    theta0_range_deg: tuple[Num, Num] = (2.0, 10.0)
    noise_counts_range: tuple[NonNeg, NonNeg] = (0.0, 0.3)
    weights: TuneWeights = field(default_factory=TuneWeights)
    prior: TunePrior = field(default_factory=TunePrior)


@section
class IdentifyFriction:
    """How the drop fit runs (``identify.friction``)."""

    dt: Pos = 0.001                 # model RK4 step [s] (the simulator's)
    rest_check_s: Pos = 1.0         # (kept for params.yaml compatibility; rest is detected, not required)
    settle_margin_s: Pos = 0.1      # samples kept after the rod stops [s]
    max_nfev: PosInt = 200          # least-squares evaluations before "did not converge"
    rel_step: Pos = 0.001           # relative finite-difference step for the ratios
    hac_lag_s: Pos = 0.05           # shortest Bartlett window of the residual correlation [s]
    model: Literal["auto", "vc", "vcq"] = "auto"
    # A plain pendulum (no wheels) given directly: its G/I [1/s^2] and I [kg m^2], both or neither.
    # 0 = the 2-RWP, G and the two wheel hypotheses from plant's masses.
    pendulum_G_over_I: NonNeg = 0.0
    pendulum_I: NonNeg = 0.0

    def __post_init__(self) -> None:
        if (self.pendulum_G_over_I > 0) != (self.pendulum_I > 0):
            raise ValueError("identify.friction: a plain pendulum needs both pendulum_G_over_I and pendulum_I "
                             "(or neither: the 2-RWP from plant's masses)")


@section
class IdentifyMotor:
    """How the step fit runs (``identify.motor``)."""

    min_settle_taus: Pos = 3.0
    max_nfev: PosInt = 200
    model: Literal["auto", "first", "electrical", "current_limit"] = "auto"


@section
class Identify:
    """How the fits run (``rwp fit friction|motor``)."""

    friction: IdentifyFriction = field(default_factory=IdentifyFriction)
    motor: IdentifyMotor = field(default_factory=IdentifyMotor)
    ra_measured: NonNeg = 0.0   # ohmmeter reading across the tested motor [ohm]; 0 = none


@section
class SynthDrops:
    """Drop tests ``rwp synth`` simulates (``synth.drops``)."""

    theta0_deg: tuple[Num, ...] = (90.0, 75.0, 105.0)
    duration_s: Pos = 30.0
    rate_hz: Pos = 500.0
    t_release_s: NonNeg = 0.5
    offset_deg: Num = 0.4
    pot_turns: Pos = 3.0
    noise_counts: NonNeg = 0.3
    wheels: Literal["free", "locked"] = "free"


@section
class SynthSteps:
    """Motor steps ``rwp synth`` simulates (``synth.steps``)."""

    wheel: Literal[1, 2] = 2
    volts: tuple[Num, ...] = (6.0, 9.0)
    t_step_s: NonNeg = 1.0
    dead_time_s: NonNeg = 0.02
    duration_s: Pos = 40.0
    rate_hz: Pos = 100.0
    noise_rad_s: NonNeg = 2.0


@section
class Synth:
    """``rwp synth``: recordings simulated from the hidden truth (``virtual_rig.truth``)."""

    seed: Int = 7
    drops: SynthDrops = field(default_factory=SynthDrops)
    steps: SynthSteps = field(default_factory=SynthSteps)


@section
class RigDrop:
    duration_s: Pos = 20.0     # [s] (firmware maximum 60 s)
    hold_deg: Num = 90.0       # where the rod is held before release [deg from upright]
    file: Str = ""             # hardware: an earlier raw recording to use instead of capturing again


@section
class RigStep:
    motor: Literal[1, 2] = 2
    volts: Num = 6.0
    pre_s: NonNeg = 1.0
    duration_s: Pos = 40.0
    file: Str = ""


@section
class RigTrial:
    controller: Literal["pd", "smc", "pid", "lqr"] = "smc"
    duration_s: Pos = 10.0
    window_deg: Pos = 10.0
    hold_deg: Num = 5.0


@section
class Rig:
    """Capture from the rig (pipeline/rig, firmware/PROTOCOL.md)."""

    port: Str = "sim"
    speed: NonNeg = 0.0
    seed: Int = 1
    engine: Engine = "python"
    drop: RigDrop = field(default_factory=RigDrop)
    step: RigStep = field(default_factory=RigStep)
    trial: RigTrial = field(default_factory=RigTrial)


@section
class Operator:
    """The virtual rig's simulated operator (``virtual_rig.operator``)."""

    drop_hold_deg: Num = 90.0    # where the rod is held before a drop [deg from upright]
    trial_hold_deg: Num = 5.0    # where it is held before a trial [deg]
    jitter_deg: NonNeg = 0.5     # 1-sigma scatter of the hold angle [deg]
    release_ms: Annotated[int, Strict(), Field(ge=0)] = 1000   # drop: let go this long after the mode starts


@section
class Faults:
    """Faults the virtual rig can be built with (``virtual_rig.faults``; all off = healthy).

    Each is one that ``rwp rig check`` must catch (:mod:`pipeline.rig.check`).
    """

    motor1_reversed: Bool = False   # motor 1 wired backwards: it turns against its command
    motor2_reversed: Bool = False
    relay1_stuck: Bool = False      # motor 1's direction relay never leaves its positive position
    relay2_stuck: Bool = False
    pot_reversed: Bool = False      # the pot reads backwards: code -> 2^bits - 1 - code
    adc_noise_counts: NonNeg = 0.0  # extra ADC noise [counts, 1 sigma] (a noisy supply or wiper)
    link_loss: Fraction = 0.0       # share of TELEMETRY frames lost on the link
    link_corrupt: Fraction = 0.0    # share of TELEMETRY frames with one bit flipped (rejected)
    firmware: Annotated[str, Strict(), Field(pattern=r"^([0-9]+\.[0-9]+\.[0-9]+)?$")] = ""  # MAJOR.MINOR.PATCH
    protocol: Annotated[int, Strict(), Field(ge=0)] = 0    # the protocol version it reports (0 = its own)

    def active(self) -> list[str]:
        return [f.name for f in dataclasses.fields(self) if getattr(self, f.name) != f.default]


def _partial(cls: type, name: str, **defaults: Any) -> type:
    """``cls``'s fields, each optional (None = the nominal value): a section of the hidden truth."""
    names = [f.name for f in dataclasses.fields(cls)]
    made = type(name, (), {"__module__": __name__, "__doc__": f"Overrides of {cls.__name__}.",
                           "__annotations__": {n: f"Optional[{cls.__annotations__[n]}]" for n in names},
                           **{n: defaults.get(n) for n in names}})
    return section(made)


TruthPlant = _partial(Plant, "TruthPlant")
TruthFriction = _partial(Friction, "TruthFriction")
TruthMotor = _partial(Motor, "TruthMotor")
TruthSensor = _partial(Sensor, "TruthSensor")


@section
class Truth:
    """The hidden true rig: the values that differ from the nominal plant, friction, motor, sensor.

    A ``truth`` given in a parameters file is the whole list of differences (``truth: {}``
    is the nominal rig); ``--set virtual_rig.truth.friction.Cv=...`` changes one of them.
    """

    plant: TruthPlant = field(default_factory=TruthPlant)            # type: ignore[valid-type]
    friction: TruthFriction = field(default_factory=TruthFriction)   # type: ignore[valid-type]
    motor: TruthMotor = field(default_factory=TruthMotor)            # type: ignore[valid-type]
    sensor: TruthSensor = field(default_factory=TruthSensor)         # type: ignore[valid-type]


def _default_truth() -> Truth:
    """The package's hidden rig: what identification should recover (not the paper's values)."""
    return Truth(plant=TruthPlant(mp=0.17), friction=TruthFriction(Cv=0.0042, Cc=0.0085, Cq=0.0),
                 motor=TruthMotor(b=7.0e-5), sensor=TruthSensor(noise_counts=0.2))


@section
class VirtualRigSettings:
    """The virtual rig (``rwp rig sim``); its design model is the nominal sections."""

    rig_id: Annotated[str, Strict(), Field(min_length=1, max_length=8)] = "VRIG-01"
    pulses_per_rev: PosInt = 16
    seed: Optional[Int] = None     # the rig's seed when it differs from rig.seed
    operator: Operator = field(default_factory=Operator)
    truth: Truth = field(default_factory=_default_truth)
    faults: Faults = field(default_factory=Faults)


@section
class PreviousFit:
    friction: Str = "data/processed/friction.json"
    motor: Str = "data/processed/motor.json"


@section
class Report:
    """``rwp report``: the previous fit, for the re-fit section."""

    previous_fit: PreviousFit = field(default_factory=PreviousFit)


MODEL_SECTIONS = ("plant", "friction", "motor", "sensor", "control", "sim", "estimate")


@section
class Params:
    """Every section of ``params.yaml``: the model's, the controllers', the simulator's and the stages'."""

    plant: Plant = field(default_factory=Plant)
    friction: Friction = field(default_factory=Friction)
    motor: Motor = field(default_factory=Motor)
    sensor: Sensor = field(default_factory=Sensor)
    control: Control = field(default_factory=Control)
    sim: Sim = field(default_factory=Sim)
    estimate: Estimate = field(default_factory=Estimate)
    tune: Tune = field(default_factory=Tune)
    identify: Identify = field(default_factory=Identify)
    synth: Synth = field(default_factory=Synth)
    rig: Rig = field(default_factory=Rig)
    virtual_rig: VirtualRigSettings = field(default_factory=VirtualRigSettings)
    report: Report = field(default_factory=Report)

    def replace(self, **sections: Any) -> "Params":
        """A copy with whole sections replaced (dataclasses.replace on this object)."""
        return dataclasses.replace(self, **sections)

    def to_dict(self, sections: tuple[str, ...] = MODEL_SECTIONS) -> dict[str, Any]:
        """Plain nested dict of ``sections`` (default: the model's), as in ``params.yaml``."""
        return {name: _plain(getattr(self, name)) for name in sections}

    def to_file_dict(self) -> dict[str, Any]:
        """Every section as a plain nested dict: a complete ``params.yaml``."""
        return self.to_dict(tuple(f.name for f in dataclasses.fields(self)))

    def truth(self) -> "Params":
        """The hidden true rig: the nominal sections with ``virtual_rig.truth`` over them."""
        tr = self.virtual_rig.truth
        return self.replace(**{name: dataclasses.replace(getattr(self, name), **{
            k: v for k, v in dataclasses.asdict(getattr(tr, name)).items() if v is not None})
            for name in ("plant", "friction", "motor", "sensor")})


def _plain(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj):
        return {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if getattr(obj, f.name) is not None}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj


# --------------------------------------------------------------------------- errors

def _explain(err: Mapping[str, Any]) -> str:
    """What a pydantic error means, in the words of the old messages."""
    kind, ctx = err["type"], err.get("ctx") or {}
    if kind in ("float_type", "float_parsing"):
        return "must be a number"
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return "must be an integer"
    if kind in ("bool_type", "bool_parsing"):
        return "must be true or false"
    if kind == "string_type":
        return "must be a string"
    if kind == "finite_number":
        return "must be a finite number"
    if kind == "greater_than":
        return "must be a positive number" if ctx.get("gt") == 0 else f"must be above {ctx.get('gt')}"
    if kind == "greater_than_equal":
        return "must be zero or positive" if ctx.get("ge") == 0 else f"must be at least {ctx.get('ge')}"
    if kind == "less_than_equal":
        return f"must be at most {ctx.get('le')}"
    if kind == "literal_error":
        return f"must be one of {ctx.get('expected', '').replace(' or ', ', ')}".replace("'", "")
    if kind in ("list_type", "tuple_type"):
        return "must be a list"
    if kind in ("too_short", "too_long"):
        return f"must have {ctx.get('max_length', ctx.get('min_length'))} items" if kind == "too_long" \
            else f"must have at least {ctx.get('min_length')} items"
    if kind == "string_too_long":
        return f"must be at most {ctx.get('max_length')} characters"
    if kind == "string_too_short":
        return "must not be empty"
    if kind == "string_pattern_mismatch":
        return "must be a version MAJOR.MINOR.PATCH (or empty)"
    if kind in ("dataclass_type", "dataclass_exact_type"):
        return "must be a mapping of keys (a section)"
    msg: str = err["msg"]
    return msg


def _section_class(root: type, path: tuple[str, ...]) -> type | None:
    """The section class at ``path`` below ``root`` (None if it is not a section)."""
    cls: Any = root
    for part in path:
        if not dataclasses.is_dataclass(cls):
            return None
        if part not in {f.name for f in dataclasses.fields(cls)}:
            return None
        cls = _unwrap(_resolve(cls, part))
    return cast(type, cls) if dataclasses.is_dataclass(cls) else None   # a class: read from annotations


def _resolve(cls: object, name: str) -> Any:
    hints = getattr(cls, "__pydantic_fields__", {})
    return hints[name].annotation if name in hints else None


def _unwrap(tp: Any) -> Any:
    while get_origin(tp) in (Annotated, Union, Optional):
        args = [a for a in get_args(tp) if a is not type(None)]
        tp = args[0]
    return tp


def _known(cls: type | None) -> str:
    return ", ".join(sorted(f.name for f in dataclasses.fields(cls))) if cls else ""


def user_error(exc: ValidationError, where: str, prefix: tuple[str, ...] = (), root: type | None = None,
               data: Any = None) -> UserError:
    """One line naming ``where`` (a file, ``--set``) and the dotted key of the first error."""
    err = exc.errors(include_url=False)[0]
    loc = tuple(prefix) + tuple(str(p) for p in err["loc"])
    dotted = ".".join(loc)
    head = f"{where}: " if where else ""
    if err["type"] in ("unexpected_keyword_argument", "extra_forbidden"):
        rel = tuple(str(p) for p in err["loc"])
        known = _known(_section_class(root or Params, rel[:-1]))
        return UserError(f"{head}{dotted}: unknown parameter" + (f" (known: {known})" if known else ""))
    if err["type"] == "value_error":     # a check across fields: the message names them
        cause = (err.get("ctx") or {}).get("error")
        return UserError(f"{head}{cause if cause is not None else err['msg']}")
    return UserError(f"{head}{dotted} = {err['input']!r}: {_explain(err)}")


# --------------------------------------------------------------------------- loading and overrides

_ADAPTER = TypeAdapter(Params)


def params_from_dict(data: Mapping[str, Any], where: str = "") -> Params:
    """:class:`Params` from a parameters mapping (absent keys: the schema's defaults).

    ``where`` names the mapping's origin (a file) in the error a bad key or value gives.
    """
    if not isinstance(data, Mapping):
        raise UserError(f"{where or 'parameters'}: expected a mapping of sections at the top level")
    try:
        return _ADAPTER.validate_python(dict(data))
    except ValidationError as exc:
        raise user_error(exc, where, data=data) from None


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Read a parameters file; a missing or malformed file is a :class:`UserError`."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise UserError(f"{path}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise UserError(f"{path}: not a text file (a parameters file is YAML)") from None
    try:
        data = yamlio.load(text, where=str(path)) or {}
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f" line {mark.line + 1}" if mark else ""
        raise UserError(f"{path}{line}: not valid YAML") from None
    if not isinstance(data, dict):
        raise UserError(f"{path}: expected a mapping of sections at the top level")
    return data


def parse_sets(items: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """``section.key=value`` items as dotted key -> value, each value parsed once by YAML 1.2."""
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise UserError(f"--set {item!r}: expected section.key=value")
        key, raw = item.split("=", 1)
        try:
            out[key.strip()] = yamlio.load(raw, where=f"--set {key.strip()}")
        except yaml.YAMLError:
            raise UserError(f"--set {key.strip()}: value {raw!r} is not valid") from None
    return out


def with_values(params: _Section, values: Mapping[str, Any], where: str = "--set") -> _Section:
    """A copy of ``params`` (or any section) with dotted-key values replaced: the one override function.

    A key must name an existing parameter (a typo is an error, never a new one);
    the values of one section are applied together and validated by the schema, so a
    wrong type or a bound broken is one :class:`UserError` naming ``where`` and the key.
    """
    tree: dict[str, Any] = {}
    for key, value in values.items():
        parts = str(key).strip().split(".")
        node, obj = tree, params
        for depth, part in enumerate(parts):
            names = {f.name for f in dataclasses.fields(obj)} if dataclasses.is_dataclass(obj) else set()
            if part not in names:
                if not dataclasses.is_dataclass(obj):
                    raise UserError(f"{where}: {key}: {'.'.join(parts[:depth])} is a value, not a section")
                raise UserError(f"{where}: {'.'.join(parts[:depth + 1])}: unknown parameter"
                                + f" (known: {_known(type(obj))})")
            obj = getattr(obj, part)
            if depth < len(parts) - 1:
                node = node.setdefault(part, {})
                if not isinstance(node, dict):
                    raise UserError(f"{where}: {key}: {'.'.join(parts[:depth + 1])} is a value, not a section")
        if dataclasses.is_dataclass(obj) and not (value is None or dataclasses.is_dataclass(value)):
            raise UserError(f"{where}: {key}: is a section, give one of its keys")
        node[parts[-1]] = _Leaf(value)
    replaced: _Section = _apply(params, tree, where, ())
    return replaced


class _Leaf:
    __slots__ = ("value",)

    def __init__(self, value: Any) -> None:
        self.value = value


def _apply(obj: Any, tree: Mapping[str, Any], where: str, prefix: tuple[str, ...]) -> Any:
    changes = {}
    for name, sub in tree.items():
        if isinstance(sub, _Leaf):
            changes[name] = sub.value
        else:
            changes[name] = _apply(getattr(obj, name), sub, where, prefix + (name,))
    try:
        return dataclasses.replace(obj, **changes)
    except ValidationError as exc:
        raise user_error(exc, where, prefix, root=type(obj)) from None


def apply_overrides(data: dict[str, Any], overrides: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """``data`` (a parameters mapping) with ``section.key=value`` overrides, checked by the schema."""
    params = with_values(params_from_dict(data), parse_sets(overrides))
    return params.to_file_dict()


def load_params(path: str | Path = "params.yaml", overrides: list[str] | tuple[str, ...] = ()) -> Params:
    """Load :class:`Params` from ``path`` with ``section.key=value`` overrides."""
    return with_values(params_from_dict(read_yaml(path), str(path)), parse_sets(list(overrides)))
