"""Parameters as frozen dataclasses, loaded from ``params.yaml``.

Each section of ``params.yaml`` that the model, the controllers and the
simulator read maps to one dataclass below; derived quantities (docs/model.md
section 1) are properties, never stored twice. Values are validated when
built, so a negative mass or a zero rate fails with a message naming the key.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

from pipeline import yamlio
from pipeline.errors import UserError

CONTROLLERS = ("pd", "smc", "pid")
ALLOCATIONS = ("equal_torque", "equal_accel", "weighted", "wheel1", "wheel2")
MODELS = ("lagrange", "paper")
SENSINGS = ("ideal", "adc")
THDD_SOURCES = ("model", "estimate", "zero")
ESTIMATORS = ("fd", "kalman", "kalman_model")
VOLTAGE_LAWS = ("firmware", "full")


def _positive(name: str, value: float) -> None:
    if not (value > 0 and math.isfinite(value)):
        raise UserError(f"{name} = {value!r}: must be a positive number")


def _non_negative(name: str, value: float) -> None:
    if not (value >= 0 and math.isfinite(value)):
        raise UserError(f"{name} = {value!r}: must be zero or positive")


def _choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise UserError(f"{name} = {value!r}: must be one of {', '.join(choices)}")


@dataclass(frozen=True)
class Plant:
    """Geometry and masses of the rod and wheels (docs/model.md section 1)."""

    m1: float = 0.21
    r1: float = 0.11
    m2: float = 0.13
    r2: float = 0.10
    mp: float = 0.16
    l: float = 0.5  # noqa: E741 (the paper's symbol)
    g: float = 9.81
    I_arm_fit: float = 0.0  # identified I_arm [kg m^2] (drop-test fit); 0 = from the masses

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name != "I_arm_fit":
                _positive(f"plant.{f.name}", getattr(self, f.name))
        _non_negative("plant.I_arm_fit", self.I_arm_fit)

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


@dataclass(frozen=True)
class Friction:
    """Pivot friction ``T_fr = sgn(thd) (Cv |thd| + Cq thd^2 + Cc)`` (paper eq. 8 plus drag).

    ``Cq`` [N m s^2/rad^2] is aerodynamic drag growing with the square of the
    speed (docs/model.md section 3); the paper has none (0).
    """

    Cv: float = 0.0031
    Cc: float = 0.011
    Cq: float = 0.0

    def __post_init__(self) -> None:
        _non_negative("friction.Cv", self.Cv)
        _non_negative("friction.Cc", self.Cc)
        _non_negative("friction.Cq", self.Cq)


@dataclass(frozen=True)
class Motor:
    """DC motor and drive (paper eqs. 4-7, docs/model.md section 4); both motors alike."""

    Ra: float = 1.06
    Kt: float = 0.0063
    Kv: float = 0.0063
    b: float = 0.0
    v_max: float = 12.0
    pwm_max: int = 255
    pwm_quantise: bool = True
    no_load_rpm: float = 18200.0
    v_rated: float = 12.0
    K: float = 54.62
    tau: float = 5.88

    def __post_init__(self) -> None:
        for name in ("Ra", "Kt", "Kv", "v_max", "no_load_rpm", "v_rated", "K", "tau"):
            _positive(f"motor.{name}", getattr(self, name))
        _non_negative("motor.b", self.b)
        if int(self.pwm_max) != self.pwm_max or self.pwm_max < 1:
            raise UserError(f"motor.pwm_max = {self.pwm_max!r}: must be a positive integer")

    @property
    def stall_torque(self) -> float:
        """Torque at ``v_max`` and standstill, ``Kt v_max / Ra`` [N m]."""
        return self.Kt * self.v_max / self.Ra


@dataclass(frozen=True)
class Sensor:
    """Multi-turn potentiometer on the ADC (docs/model.md section 7)."""

    adc_bits: int = 10
    pot_turns: float = 3.0
    upright_counts: float = 512.0
    noise_counts: float = 0.0

    def __post_init__(self) -> None:
        if int(self.adc_bits) != self.adc_bits or not 4 <= self.adc_bits <= 24:
            raise UserError(f"sensor.adc_bits = {self.adc_bits!r}: must be an integer in 4..24")
        _positive("sensor.pot_turns", self.pot_turns)
        _non_negative("sensor.noise_counts", self.noise_counts)
        if not 0 <= self.upright_counts <= 2**self.adc_bits - 1:
            raise UserError(f"sensor.upright_counts = {self.upright_counts!r}: "
                            f"must lie on the ADC's range 0..{2**self.adc_bits - 1}")

    @property
    def rad_per_count(self) -> float:
        """ADC step in rod angle [rad]: the pot's travel over the ADC's codes."""
        return 2 * math.pi * self.pot_turns / 2**self.adc_bits


@dataclass(frozen=True)
class PDGains:
    """Nonlinear PD (paper eq. 15)."""

    kp: float = 15.0
    kd: float = 15.0

    def __post_init__(self) -> None:
        _positive("control.pd.kp", self.kp)
        _positive("control.pd.kd", self.kd)


@dataclass(frozen=True)
class SMCGains:
    """Sliding mode with boundary layer (paper eqs. 21-35)."""

    eta: float = 10.0
    gamma: float = 2.0
    delta: float = 0.1

    def __post_init__(self) -> None:
        for name in ("eta", "gamma", "delta"):
            _positive(f"control.smc.{name}", getattr(self, name))


@dataclass(frozen=True)
class PIDGains:
    """PID baseline of the paper's ref. [13], optional gravity/friction feed-forward."""

    kp: float = 30.0
    ki: float = 1.0
    kd: float = 2.0
    feedforward: bool = False
    integ_max: float = 1.0

    def __post_init__(self) -> None:
        _positive("control.pid.kp", self.kp)
        _non_negative("control.pid.ki", self.ki)
        _non_negative("control.pid.kd", self.kd)
        _positive("control.pid.integ_max", self.integ_max)


@dataclass(frozen=True)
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

    enabled: bool = False
    enter_periods: int = 1
    exit_periods: int = 5
    max_rate: float = 0.05
    max_offset_counts: float = 0.4
    flicker_periods: int = 250
    flicker_max: int = 15

    def __post_init__(self) -> None:
        if int(self.flicker_max) != self.flicker_max or not 0 <= self.flicker_max <= 255:
            raise UserError(f"control.rest.flicker_max = {self.flicker_max!r}: must be an integer in 0..255")
        for name in ("enter_periods", "exit_periods", "flicker_periods"):
            if int(getattr(self, name)) != getattr(self, name) or not 1 <= getattr(self, name) <= 255:
                raise UserError(f"control.rest.{name} = {getattr(self, name)!r}: must be an integer in 1..255")
        _non_negative("control.rest.max_rate", self.max_rate)
        _non_negative("control.rest.max_offset_counts", self.max_offset_counts)


@dataclass(frozen=True)
class Control:
    """What the firmware does each control period (docs/model.md sections 5-7)."""

    rate_hz: float = 500.0
    thdd: str = "model"
    estimator: str = "fd"
    fd_cutoff_hz: float = 0.0
    allocation: str = "equal_torque"
    weight: float = 0.5
    voltage_law: str = "firmware"
    pd: PDGains = field(default_factory=PDGains)
    smc: SMCGains = field(default_factory=SMCGains)
    pid: PIDGains = field(default_factory=PIDGains)
    rest: Rest = field(default_factory=Rest)

    def __post_init__(self) -> None:
        _positive("control.rate_hz", self.rate_hz)
        _choice("control.thdd", self.thdd, THDD_SOURCES)
        _choice("control.estimator", self.estimator, ESTIMATORS)
        _non_negative("control.fd_cutoff_hz", self.fd_cutoff_hz)
        _choice("control.allocation", self.allocation, ALLOCATIONS)
        _choice("control.voltage_law", self.voltage_law, VOLTAGE_LAWS)
        if not 0 <= self.weight <= 1:
            raise UserError(f"control.weight = {self.weight!r}: must lie in [0, 1]")


@dataclass(frozen=True)
class Sim:
    """The simulation run: model reading, sensing, integration, initial state."""

    model: str = "lagrange"
    sensing: str = "ideal"
    dt: float = 0.001
    duration: float = 10.0
    theta0_deg: float = 5.0
    settle_band_deg: float = 1.0
    fall_limit_deg: float = 90.0
    seed: int = 1
    recovery_s: float = 5.0     # the after-recovery metrics count from here [s]

    def __post_init__(self) -> None:
        _choice("sim.model", self.model, MODELS)
        _choice("sim.sensing", self.sensing, SENSINGS)
        _positive("sim.dt", self.dt)
        _positive("sim.duration", self.duration)
        _positive("sim.settle_band_deg", self.settle_band_deg)
        _positive("sim.fall_limit_deg", self.fall_limit_deg)
        _non_negative("sim.recovery_s", self.recovery_s)
        if not math.isfinite(self.theta0_deg) or abs(self.theta0_deg) >= self.fall_limit_deg:
            raise UserError(f"sim.theta0_deg = {self.theta0_deg!r}: must be finite and inside "
                            f"sim.fall_limit_deg = {self.fall_limit_deg}")
        if self.duration / self.dt > 5e7:
            raise UserError(f"sim.duration / sim.dt = {self.duration / self.dt:.3g} steps: too many")


@dataclass(frozen=True)
class Estimate:
    """Angle estimators (pipeline/estimate/): noise intensities and the loop's update rule.

    The intensities are tuned by maximum likelihood on the innovations of a
    recording (``rwp estimate tune``); the measurement noise comes from the
    sensor section. ``deadzone``, ``edge_var_ratio`` and ``law_uses_estimate``
    shape the fixed-gain form the controller runs (pipeline/estimate/loop.py).
    """

    jerk_psd: float = 29.0          # kinematic filter: white jerk [rad^2/s^5]
    bias_psd: float = 1.0           # model-aided: random-walk disturbance acceleration [rad^2/s^5]
    accel_psd: float = 0.031        # model-aided: white acceleration on thd [rad^2/s^3]
    deadzone: bool = True           # loop: correct only by how far the prediction leaves the code's cell
    edge_var_ratio: float = 0.1     # loop: measurement variance of that update over q^2/12
    law_uses_estimate: bool = True  # loop: the law sees the estimator's angle, not the ADC's
    friction_in_prediction: bool = True  # loop, model-aided: Karnopp friction (eq. 8) in the prediction

    def __post_init__(self) -> None:
        _positive("estimate.jerk_psd", self.jerk_psd)
        _positive("estimate.bias_psd", self.bias_psd)
        _non_negative("estimate.accel_psd", self.accel_psd)
        _positive("estimate.edge_var_ratio", self.edge_var_ratio)


@dataclass(frozen=True)
class Params:
    """Everything the model, controllers and simulator read."""

    plant: Plant = field(default_factory=Plant)
    friction: Friction = field(default_factory=Friction)
    motor: Motor = field(default_factory=Motor)
    sensor: Sensor = field(default_factory=Sensor)
    control: Control = field(default_factory=Control)
    sim: Sim = field(default_factory=Sim)
    estimate: Estimate = field(default_factory=Estimate)

    def replace(self, **sections: Any) -> "Params":
        """A copy with whole sections replaced (dataclasses.replace on this object)."""
        return dataclasses.replace(self, **sections)

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict, as in ``params.yaml``."""
        return dataclasses.asdict(self)


# --------------------------------------------------------------------------- loading

def _build(cls: type, data: Mapping[str, Any], where: str) -> Any:
    """Build dataclass ``cls`` from ``data``, rejecting unknown keys and wrong types."""
    if not isinstance(data, Mapping):
        raise UserError(f"{where}: expected a mapping, got {type(data).__name__}")
    known = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise UserError(f"{where}.{unknown[0]}: unknown parameter "
                        f"(known: {', '.join(sorted(known))})")
    kwargs = {}
    for name, value in data.items():
        f = known[name]
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        key = f"{where}.{name}"
        if dataclasses.is_dataclass(default):
            kwargs[name] = _build(type(default), value, key)
        else:
            kwargs[name] = _coerce(key, value, default)
    return cls(**kwargs)


def _coerce(key: str, value: Any, default: Any) -> Any:
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise UserError(f"{key} = {value!r}: must be true or false")
        return value
    if isinstance(default, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise UserError(f"{key} = {value!r}: must be a number")
        if isinstance(default, int) and value != int(value):
            raise UserError(f"{key} = {value!r}: must be an integer")
        return type(default)(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise UserError(f"{key} = {value!r}: must be a string")
        return value
    return value


MODEL_SECTIONS = tuple(f.name for f in dataclasses.fields(Params))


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
        data = yamlio.load(text) or {}
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f" line {mark.line + 1}" if mark else ""
        raise UserError(f"{path}{line}: not valid YAML") from None
    if not isinstance(data, dict):
        raise UserError(f"{path}: expected a mapping of sections at the top level")
    return data


def apply_overrides(data: dict[str, Any], overrides: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """Apply ``section.key=value`` overrides (values parsed as YAML) to a copy of ``data``.

    A key must already exist in ``data``: a typo is an error, never a new parameter.
    """
    import copy

    data = copy.deepcopy(data)
    for item in overrides:
        if "=" not in item:
            raise UserError(f"--set {item!r}: expected section.key=value")
        key, raw = item.split("=", 1)
        parts = key.strip().split(".")
        node = data
        for depth, part in enumerate(parts[:-1]):
            if not isinstance(node, dict) or part not in node:
                raise UserError(f"--set {key}: unknown parameter "
                                f"'{'.'.join(parts[:depth + 1])}'")
            node = node[part]
        if not isinstance(node, dict) or parts[-1] not in node:
            raise UserError(f"--set {key}: unknown parameter")
        if isinstance(node[parts[-1]], dict):
            raise UserError(f"--set {key}: is a section, give one of its keys")
        try:
            node[parts[-1]] = yamlio.load(raw)
        except yaml.YAMLError:
            raise UserError(f"--set {key}: value {raw!r} is not valid") from None
    return data


def params_from_dict(data: Mapping[str, Any]) -> Params:
    """Build :class:`Params` from the model sections of a parameters mapping."""
    kwargs = {}
    for f in dataclasses.fields(Params):
        if f.name in data:
            kwargs[f.name] = _build(type(f.default_factory()), data[f.name], f.name)
    return Params(**kwargs)


def load_params(path: str | Path = "params.yaml", overrides: list[str] | tuple[str, ...] = ()) -> Params:
    """Load :class:`Params` from ``path`` with ``section.key=value`` overrides."""
    return params_from_dict(apply_overrides(read_yaml(path), list(overrides)))
