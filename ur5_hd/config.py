"""Typed, validated configuration.

Two YAML files describe a run:

* ``configs/ur5.yaml`` -- the physics of the arm and its gears (:class:`RobotConfig`);
* ``configs/default.yaml`` -- the scenario: trajectory, identification, control,
  simulation and outputs (:class:`ScenarioConfig`), which names the robot file.

Every physical number is written as a *quantity* ``{value: ..., unit: ..., source: ...}``.
The loader checks the unit against the one the field expects (so a value in the wrong unit
is an error, not a silent bug), rejects unknown keys and wrong types, and runs each
dataclass's physical checks. All errors are :class:`~ur5_hd.errors.ConfigError` naming the
dotted key, the value and what is allowed.

Inside the package everything is SI with angles in radians; fields whose name ends in
``_deg`` are the only degrees, and each has a radian property.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
import yaml

from ur5_hd import validation as v
from ur5_hd.errors import ConfigError

CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"
DEFAULT_ROBOT = CONFIG_DIR / "ur5.yaml"
DEFAULT_SCENARIO = CONFIG_DIR / "default.yaml"
N_JOINTS = 6


@dataclass(frozen=True)
class Unit:
    """Marks a dataclass field as a physical quantity written ``{value, unit, source}``."""

    symbol: str


Vec3 = tuple[float, float, float]
Vec6 = tuple[float, float, float, float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


# --------------------------------------------------------------------------------------
# Generic loader
# --------------------------------------------------------------------------------------

def _type_name(tp) -> str:
    origin = typing.get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_type_name(args[0])}"
        return f"a list of {len(args)} items"
    if origin in (Union, types.UnionType):
        return " or ".join(_type_name(a) for a in typing.get_args(tp))
    if dataclasses.is_dataclass(tp):
        return f"a mapping with keys {[f.name for f in dataclasses.fields(tp)]}"
    if origin is dict:
        return "a mapping"
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string",
            type(None): "null"}.get(tp, str(tp))


def _convert(tp, value, key: str):
    """Convert a YAML value to the annotated type ``tp`` or raise ConfigError."""
    origin = typing.get_origin(tp)
    if origin is Annotated:
        base, *meta = typing.get_args(tp)
        unit = next((m for m in meta if isinstance(m, Unit)), None)
        if unit is None:
            return _convert(base, value, key)
        if not isinstance(value, dict) or "value" not in value:
            raise ConfigError(key, value, f"a quantity {{value: ..., unit: '{unit.symbol}', "
                                          "source: ...}}")
        extra = set(value) - {"value", "unit", "source"}
        if extra:
            raise ConfigError(f"{key}.{sorted(extra)[0]}", value[sorted(extra)[0]],
                              "only the keys value, unit, source")
        if value.get("unit") != unit.symbol:
            raise ConfigError(f"{key}.unit", value.get("unit"), f"'{unit.symbol}'")
        return _convert(base, value["value"], f"{key}.value")
    if origin is Literal:
        if value not in typing.get_args(tp):
            raise ConfigError(key, value, _type_name(tp))
        return value
    if origin in (Union, types.UnionType):
        if isinstance(value, dict) and _dataclass_of(tp) is not None:
            return from_mapping(_dataclass_of(tp), value, key)   # its own, precise errors
        for arg in typing.get_args(tp):
            try:
                return _convert(arg, value, key)
            except ConfigError:
                continue
        raise ConfigError(key, value, _type_name(tp))
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(key, value, _type_name(tp))
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], x, f"{key}[{i}]") for i, x in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(key, value, f"a list of exactly {len(args)} items")
        return tuple(_convert(a, x, f"{key}[{i}]") for i, (a, x) in enumerate(zip(args, value)))
    if origin is dict:
        kt, vt = typing.get_args(tp)
        if not isinstance(value, dict):
            raise ConfigError(key, value, "a mapping")
        return {_convert(kt, k, key): _convert(vt, x, f"{key}.{k}") for k, x in value.items()}
    if dataclasses.is_dataclass(tp):
        return from_mapping(tp, value, key)
    if tp is float:
        if isinstance(value, str):
            try:
                float(value)
            except ValueError:
                pass
            else:  # YAML 1.1 reads 1.6e4 (no dot, no exponent sign) as text
                raise ConfigError(key, value, "a number (YAML reads this as text: write it "
                                              "with a dot and a signed exponent, e.g. 1.6e+4)")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(key, value, "a number")
        if not np.isfinite(value):
            raise ConfigError(key, value, "a finite number")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(key, value, "an integer")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(key, value, "true or false")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(key, value, "a string")
        return value
    if tp is type(None):
        if value is not None:
            raise ConfigError(key, value, "null")
        return None
    raise TypeError(f"unsupported config type {tp!r} at {key}")  # programming error


def from_mapping(cls, data, key: str = ""):
    """Build the frozen dataclass ``cls`` from a mapping, validating every field."""
    if not isinstance(data, dict):
        raise ConfigError(key or cls.__name__, data, _type_name(cls))
    hints = typing.get_type_hints(cls, include_extras=True)
    names = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise ConfigError(f"{key}.{unknown[0]}" if key else unknown[0], data[unknown[0]],
                          f"a known key of {cls.__name__}: {sorted(names)}")
    kwargs = {}
    for name, f in names.items():
        sub = f"{key}.{name}" if key else name
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(sub, "<missing>", f"a value ({_type_name(hints[name])})")
            continue
        kwargs[name] = _convert(hints[name], data[name], sub)
    try:
        obj = cls(**kwargs)
    except ConfigError as exc:
        if key and not exc.key.startswith(key):
            raise ConfigError(f"{key}.{exc.key}", exc.value, exc.allowed) from None
        raise
    return obj


def to_mapping(obj) -> Any:
    """Inverse of :func:`from_mapping`: plain YAML-able data, quantities re-wrapped."""
    if dataclasses.is_dataclass(obj):
        hints = typing.get_type_hints(type(obj), include_extras=True)
        out = {}
        for f in dataclasses.fields(obj):
            if not f.init:
                continue
            val = to_mapping(getattr(obj, f.name))
            tp = hints[f.name]
            if typing.get_origin(tp) is Annotated:
                unit = next((m for m in typing.get_args(tp)[1:] if isinstance(m, Unit)), None)
                if unit is not None:
                    val = {"value": val, "unit": unit.symbol}
            out[f.name] = val
        return out
    if isinstance(obj, tuple):
        return [to_mapping(x) for x in obj]
    if isinstance(obj, dict):
        return {k: to_mapping(x) for k, x in obj.items()}
    return obj


def digest(*objs) -> str:
    """Stable sha256 hex digest of configs/arrays, for cache keys."""
    h = hashlib.sha256()
    for obj in objs:
        if isinstance(obj, np.ndarray):
            h.update(str(obj.shape).encode())
            h.update(np.ascontiguousarray(obj, dtype=float).tobytes())
        else:
            h.update(json.dumps(to_mapping(obj), sort_keys=True, default=str).encode())
    return h.hexdigest()[:20]


def read_yaml(path: str | Path) -> dict:
    """Read a YAML mapping, turning I/O and syntax problems into ConfigError."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError("config file", str(path), f"a readable file ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError("config file", str(path), f"valid YAML ({where}{what})") from None
    if not isinstance(data, dict):
        raise ConfigError("config file", str(path), "a YAML mapping at top level")
    return data


# --------------------------------------------------------------------------------------
# Robot physics (configs/ur5.yaml)
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class DHTable:
    """Denavit-Hartenberg table (seed Table 2): H = Tz(d) Rz(theta) Tx(a) Rx(alpha)."""

    d: Annotated[Vec6, Unit("m")]
    a: Annotated[Vec6, Unit("m")]
    alpha_deg: Annotated[Vec6, Unit("deg")]
    source: str = ""

    @property
    def alpha(self) -> np.ndarray:
        """Link twists [rad]."""
        return np.deg2rad(self.alpha_deg)


@dataclass(frozen=True)
class Box:
    """A parallelepiped: centre and full edge lengths in the body frame [m]."""

    center: Annotated[Vec3, Unit("m")]
    size: Annotated[Vec3, Unit("m")]

    def __post_init__(self):
        for i, s in enumerate(self.size):
            v.positive(f"size.value[{i}]", s)


@dataclass(frozen=True)
class Link:
    """Rigid link i in DH frame i (seed Table 1): mass [kg], CoM [m], inertia about the CoM
    with axes of frame i [kg m^2], and the parallelepiped that draws it."""

    name: str
    mass: Annotated[float, Unit("kg")]
    com: Annotated[Vec3, Unit("m")]
    inertia: Annotated[Mat3, Unit("kg m^2")]
    box: Box
    source: str = ""

    def __post_init__(self):
        v.positive("mass.value", self.mass)
        v.inertia_matrix("inertia.value", self.inertia)


@dataclass(frozen=True)
class Payload:
    """A rigid payload (tool and load) fixed to link 6, in the flange frame (= DH frame 6):
    mass [kg], centre of mass [m] and inertia about the centre of mass [kg m^2] (zero unless
    given: a point mass). The UR5 is rated for 5 kg (shared/reference/ur5_cb3.md)."""

    mass: Annotated[float, Unit("kg")]
    com: Annotated[Vec3, Unit("m")] = (0.0, 0.0, 0.0)
    inertia: Annotated[Mat3, Unit("kg m^2")] = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    source: str = ""

    def __post_init__(self):
        v.positive("mass.value", self.mass, strict=False)
        v.as_array("com.value", self.com, (3,))
        v.inertia_matrix("inertia.value", self.inertia, definite=False)


@dataclass(frozen=True)
class GearSize:
    """Datasheet of one Harmonic Drive unit size (shared/reference/harmonic_drive_hfus.md)."""

    ratio: Annotated[float, Unit("1")]
    input_inertia: Annotated[float, Unit("kg m^2")]
    T1: Annotated[float, Unit("Nm")]
    T2: Annotated[float, Unit("Nm")]
    K1: Annotated[float, Unit("Nm/rad")]
    K2: Annotated[float, Unit("Nm/rad")]
    K3: Annotated[float, Unit("Nm/rad")]
    rated_torque: Annotated[float, Unit("Nm")]
    repeated_peak_torque: Annotated[float, Unit("Nm")]
    average_torque: Annotated[float, Unit("Nm")]
    momentary_peak_torque: Annotated[float, Unit("Nm")]
    max_input_speed_rpm: Annotated[float, Unit("rpm")]
    source: str = ""

    def __post_init__(self):
        for name in ("ratio", "input_inertia", "T1", "K1", "K2", "K3", "rated_torque",
                     "repeated_peak_torque", "average_torque", "momentary_peak_torque",
                     "max_input_speed_rpm"):
            v.positive(f"{name}.value", getattr(self, name))
        if self.T2 <= self.T1:
            raise ConfigError("T2.value", self.T2, f"a torque > T1 = {self.T1} Nm")

    @property
    def max_input_speed(self) -> float:
        """Maximum input (wave-generator) speed [rad/s]."""
        return self.max_input_speed_rpm * 2 * np.pi / 60


@dataclass(frozen=True)
class Friction:
    """Friction of seed section 2.2 (per joint, same for both sizes).

    The report writes the wave-generator Coulomb torques signed: ``wg_coulomb_plus`` acts
    for positive motor speed, ``wg_coulomb_minus`` (negative) for negative speed; likewise
    for the flexspline."""

    wg_viscous: Annotated[float, Unit("Nm s/rad")]
    wg_coulomb_plus: Annotated[float, Unit("Nm")]
    wg_coulomb_minus: Annotated[float, Unit("Nm")]
    flexspline_coulomb_plus: Annotated[float, Unit("Nm")]
    flexspline_coulomb_minus: Annotated[float, Unit("Nm")]
    source: str = ""

    def __post_init__(self):
        v.positive("wg_viscous.value", self.wg_viscous, strict=False)
        v.positive("wg_coulomb_plus.value", self.wg_coulomb_plus, strict=False)
        v.positive("flexspline_coulomb_plus.value", self.flexspline_coulomb_plus, strict=False)
        if self.wg_coulomb_minus > 0:
            raise ConfigError("wg_coulomb_minus.value", self.wg_coulomb_minus,
                              "a torque <= 0 (it acts for negative speed)")
        if self.flexspline_coulomb_minus > 0:
            raise ConfigError("flexspline_coulomb_minus.value", self.flexspline_coulomb_minus,
                              "a torque <= 0 (it acts for negative speed)")


@dataclass(frozen=True)
class JointLimits:
    """UR5 joint limits (shared/reference/ur5_cb3.md)."""

    position_deg: Annotated[Vec6, Unit("deg")]
    speed_deg_s: Annotated[Vec6, Unit("deg/s")]
    torque: Annotated[Vec6, Unit("Nm")]
    source: str = ""

    def __post_init__(self):
        for name in ("position_deg", "speed_deg_s", "torque"):
            for i, x in enumerate(getattr(self, name)):
                v.positive(f"{name}.value[{i}]", x)

    @property
    def position(self) -> np.ndarray:
        """Symmetric position limit |q_i| <= position[i] [rad]."""
        return np.deg2rad(self.position_deg)

    @property
    def speed(self) -> np.ndarray:
        """Joint speed limit [rad/s]."""
        return np.deg2rad(self.speed_deg_s)


Integrator = Literal["Euler", "implicitfast", "implicit", "RK4", "discrete"]

@dataclass(frozen=True)
class Physics:
    """Simulation physics. ``timestep`` [s] / ``integrator`` converge the stiffest mode
    (``simulation.accuracy: converged``); ``fast_timestep`` [s] / ``fast_integrator`` are the
    cheapest setting whose tracking converges (``accuracy: fast``; null: the converged one).
    Both were chosen by scripts/timestep_study.py."""

    gravity: Annotated[Vec3, Unit("m/s^2")]
    timestep: Annotated[float, Unit("s")]
    integrator: Integrator
    friction_solref_timeconst: Annotated[float, Unit("s")]
    friction_solimp_impedance: Annotated[float, Unit("1")]
    rotor_placeholder_mass: Annotated[float, Unit("kg")]
    #: MuJoCo noslip iterations: remove the soft frictionloss constraint's creep at standstill
    noslip_iterations: int = 1
    fast_timestep: Annotated[float, Unit("s")] | None = None
    fast_integrator: Integrator | None = None
    source: str = ""

    @property
    def converged(self) -> tuple[float, str]:
        """The converged (timestep [s], integrator), also of a physics made fast by
        :meth:`RobotConfig.at_accuracy`."""
        return getattr(self, "_converged", (self.timestep, self.integrator))

    def __post_init__(self):
        v.positive("timestep.value", self.timestep)
        if self.fast_timestep is not None:
            v.positive("fast_timestep.value", self.fast_timestep)
            if self.fast_timestep > 0.01:
                raise ConfigError("fast_timestep.value", self.fast_timestep, "a step <= 0.01 s")
        if not 0 <= self.noslip_iterations <= 100:
            raise ConfigError("noslip_iterations", self.noslip_iterations,
                              "an integer 0..100 (0: the frictionloss constraint creeps)")
        if self.timestep > 0.01:
            raise ConfigError("timestep.value", self.timestep, "a step <= 0.01 s")
        v.positive("friction_solref_timeconst.value", self.friction_solref_timeconst)
        if (self.fast_timestep is None) != (self.fast_integrator is None):
            raise ConfigError("fast_timestep" if self.fast_timestep is None else "fast_integrator",
                              None, "a value (fast_timestep and fast_integrator go together)")
        if not 0 < self.friction_solimp_impedance < 1:
            raise ConfigError("friction_solimp_impedance.value", self.friction_solimp_impedance,
                              "a number in (0, 1)")
        v.positive("rotor_placeholder_mass.value", self.rotor_placeholder_mass)
        if self.rotor_placeholder_mass > 1e-9:
            raise ConfigError("rotor_placeholder_mass.value", self.rotor_placeholder_mass,
                              "a numerical placeholder <= 1e-9 kg (the rotors add no mass)")


@dataclass(frozen=True)
class RobotConfig:
    """The whole arm: kinematics, links, gears, friction, limits and physics."""

    dh: DHTable
    base: Box
    links: tuple[Link, Link, Link, Link, Link, Link]
    gears: dict[str, GearSize]
    joint_gears: tuple[str, str, str, str, str, str]
    friction: Friction
    limits: JointLimits
    physics: Physics
    home_deg: Annotated[Vec6, Unit("deg")]
    payload: Payload | None = None
    name: str = "ur5_hd"
    source: str = ""

    def __post_init__(self):
        for i, g in enumerate(self.joint_gears):
            if g not in self.gears:
                raise ConfigError(f"joint_gears[{i}]", g, f"a gear defined under gears: "
                                                          f"{sorted(self.gears)}")
        for i, q in enumerate(self.home_deg):
            if abs(q) > self.limits.position_deg[i]:
                raise ConfigError(f"home_deg.value[{i}]", q,
                                  f"|q| <= {self.limits.position_deg[i]} deg")

    @property
    def home(self) -> np.ndarray:
        """Home configuration [rad]."""
        return np.deg2rad(self.home_deg)

    def at_accuracy(self, accuracy: str) -> "RobotConfig":
        """This robot with the physics step of ``simulation.accuracy`` = ``accuracy``:
        ``converged`` keeps ``physics.timestep``/``integrator``, ``fast`` takes
        ``physics.fast_timestep``/``fast_integrator`` (each null one: the converged value)."""
        ph = self.physics
        if accuracy == "converged":
            return self
        if accuracy != "fast":
            raise ConfigError("simulation.accuracy", accuracy, "'converged' or 'fast'")
        fast = dataclasses.replace(ph, timestep=ph.fast_timestep or ph.timestep,
                                   integrator=ph.fast_integrator or ph.integrator)
        if fast == ph:
            return self
        # remembered outside the fields (not in YAML, digests or comparisons): the coupled
        # check linearises the converged step (:meth:`converged_physics`)
        object.__setattr__(fast, "_converged", ph.converged)
        return dataclasses.replace(self, physics=fast)

    def converged_physics(self) -> "RobotConfig":
        """This robot with its converged physics step (itself unless made fast by
        :meth:`at_accuracy`): what the coupled stability check linearises."""
        ph = self.physics
        dt, integ = ph.converged
        if (dt, integ) == (ph.timestep, ph.integrator):
            return self
        return dataclasses.replace(self, physics=dataclasses.replace(ph, timestep=dt,
                                                                     integrator=integ))

    def gear(self, joint: int) -> GearSize:
        """Gear data of joint ``joint`` (0-based)."""
        return self.gears[self.joint_gears[joint]]

    def gear_array(self, name: str) -> np.ndarray:
        """One datasheet value per joint (6,), e.g. ``gear_array("repeated_peak_torque")``
        [Nm] or ``gear_array("max_input_speed")`` [rad/s]; units as on :class:`GearSize`."""
        return np.array([getattr(self.gear(i), name) for i in range(len(self.joint_gears))],
                        dtype=float)


def load_robot(path: str | Path | None = None, data: dict | None = None) -> RobotConfig:
    """Load and validate ``configs/ur5.yaml`` (or ``path``, or an already-read mapping)."""
    src = str(path or DEFAULT_ROBOT)
    raw = data if data is not None else read_yaml(path or DEFAULT_ROBOT)
    if is_scenario(raw):
        raise ConfigError("config file", src, "a robot YAML such as configs/ur5.yaml, not a "
                                              "scenario file (its 'robot:' key names the robot "
                                              "YAML)")
    try:
        return from_mapping(RobotConfig, raw)
    except ConfigError as exc:
        raise ConfigError(exc.key, exc.value, exc.allowed, source=src) from None


# --------------------------------------------------------------------------------------
# Scenario (configs/default.yaml)
# --------------------------------------------------------------------------------------
# Each section below belongs to one part of the pipeline; its fields are documented in the
# README's config table. Sections are filled in by the module that uses them.

@dataclass(frozen=True)
class TrajectoryConfig:
    """Desired workspace trajectory (seed section 3); see :mod:`ur5_hd.trajectory`.

    The flange follows ``p = (cx + a cos phi, cy + b sin phi, height)`` [m] with a fixed
    orientation ``R = Rz(yaw) Ry(pitch) Rx(roll)`` from ``orientation_rpy_deg``; ``phi(t)``
    [rad] starts at ``start_phase_deg`` and turns at ``angular_velocity`` [rad/s] (after the
    ramp of ``start: smooth``) in ``direction`` (seen from +z). The run lasts the start ramp
    plus ``laps`` laps at speed, sampled every ``sample_period`` [s]."""

    center: Annotated[tuple[float, float], Unit("m")]
    semi_axes: Annotated[tuple[float, float], Unit("m")]
    height: Annotated[float, Unit("m")]
    start_phase_deg: Annotated[float, Unit("deg")]
    direction: Literal["counterclockwise", "clockwise"]
    angular_velocity: Annotated[float, Unit("rad/s")]
    start: Literal["smooth", "abrupt"]
    ramp_time: Annotated[float, Unit("s")]
    laps: Annotated[float, Unit("1")]
    sample_period: Annotated[float, Unit("s")]
    orientation_rpy_deg: Annotated[Vec3, Unit("deg")]

    def __post_init__(self):
        for i, s in enumerate(self.semi_axes):
            v.positive(f"semi_axes.value[{i}]", s)
        v.positive("angular_velocity.value", self.angular_velocity)
        v.positive("ramp_time.value", self.ramp_time)
        v.positive("laps.value", self.laps)
        v.positive("sample_period.value", self.sample_period)
        if self.sample_period > 0.1:
            raise ConfigError("sample_period.value", self.sample_period, "a period <= 0.1 s")

    @property
    def start_phase(self) -> float:
        """Phase at t = 0 [rad]."""
        return float(np.deg2rad(self.start_phase_deg))

    @property
    def sign(self) -> float:
        """+1 counterclockwise (phi increasing), -1 clockwise [1]."""
        return 1.0 if self.direction == "counterclockwise" else -1.0

    @property
    def orientation_rpy(self) -> np.ndarray:
        """Fixed flange orientation as roll, pitch, yaw [rad]."""
        return np.deg2rad(self.orientation_rpy_deg)


@dataclass(frozen=True)
class IKConfig:
    """Inverse kinematics with mink; see :mod:`ur5_hd.ik`.

    Each sample is iterated until the flange is within ``position_tolerance`` [m] and
    ``orientation_tolerance`` [rad] of the target. ``damping`` [1] is mink's
    Levenberg-Marquardt term on the step (it vanishes at convergence, so the fixed point
    is the exact IK). ``initial_guess_deg`` null means the robot's ``home_deg``.
    ``spectral_samples`` phase samples per lap carry the spectral derivatives;
    ``min_singular_value`` [m] is the smallest singular value of the 6x6 flange Jacobian
    ``[v; omega] = J dq`` allowed along the path."""

    solver: Literal["daqp", "quadprog"]
    position_tolerance: Annotated[float, Unit("m")]
    orientation_tolerance: Annotated[float, Unit("rad")]
    max_iterations: int
    max_iterations_first: int
    position_cost: Annotated[float, Unit("1/m")]
    orientation_cost: Annotated[float, Unit("1/rad")]
    damping: Annotated[float, Unit("1")]
    initial_guess_deg: Annotated[Vec6, Unit("deg")] | None
    spectral_samples: int
    min_singular_value: Annotated[float, Unit("m")]

    def __post_init__(self):
        v.positive("position_tolerance.value", self.position_tolerance)
        v.positive("orientation_tolerance.value", self.orientation_tolerance)
        for name in ("max_iterations", "max_iterations_first"):
            if getattr(self, name) < 1:
                raise ConfigError(name, getattr(self, name), "an integer >= 1")
        v.positive("position_cost.value", self.position_cost)
        v.positive("orientation_cost.value", self.orientation_cost)
        v.positive("damping.value", self.damping, strict=False)
        if self.spectral_samples < 32 or self.spectral_samples % 2:
            raise ConfigError("spectral_samples", self.spectral_samples, "an even integer >= 32")
        v.positive("min_singular_value.value", self.min_singular_value, strict=False)

    @property
    def initial_guess(self) -> np.ndarray | None:
        """IK initial guess [rad], or None for the robot's home configuration."""
        return None if self.initial_guess_deg is None else np.deg2rad(self.initial_guess_deg)


@dataclass(frozen=True)
class IdentificationConfig:
    """Identification experiments (seed sections 4, 6.2); see :mod:`ur5_hd.identification`.

    Inertia (gravity off): at the pose ``q0_deg`` every joint follows the integrated ramp
    ``q0 + slope t^2 / 2`` of one row of ``slopes`` [rad/s^2] under the test-rig drive
    controller (a motor-side PD tuned from the rotor inertia alone: bandwidth
    ``drive_bandwidth`` [Hz], damping ratio ``drive_damping`` [1]). The protocol estimate
    ``M_kk = T_k / ddq_k`` uses the flexspline torque and link acceleration averaged over the
    ``measure_window`` [s] ending at ``measure_time`` [s]; the least-squares fit uses every
    control-period reading up to ``fit_duration`` [s], where the velocity is negligible.
    ``report_average`` [kg m^2] is Table 3's printed average. ``inertia_source`` picks the
    J_i handed to the controller.

    Gravity: ``hold_samples`` configurations of the reference trajectory are held at rest by
    the drive controller with an integral term on the link angle (bandwidth
    ``hold_integral_bandwidth`` [Hz]) for ``hold_time`` [s]; the flexspline torques are
    averaged over the last ``hold_read_window`` [s]. Each hold starts with the springs
    carrying the model's hold torque (``hold_start: model``, settles at once) or unloaded
    (``unloaded``: the arm is released and the controller must find the torque; needs
    ``hold_time`` of about 1 s)."""

    q0_deg: Annotated[Vec6, Unit("deg")]
    slopes: Annotated[tuple[Vec6, ...], Unit("rad/s^2")]
    report_average: Annotated[Vec6, Unit("kg m^2")]
    measure_time: Annotated[float, Unit("s")]
    measure_window: Annotated[float, Unit("s")]
    fit_duration: Annotated[float, Unit("s")]
    drive_bandwidth: Annotated[float, Unit("Hz")]
    drive_damping: Annotated[float, Unit("1")]
    hold_samples: int
    hold_time: Annotated[float, Unit("s")]
    hold_read_window: Annotated[float, Unit("s")]
    hold_integral_bandwidth: Annotated[float, Unit("Hz")]
    hold_start: Literal["model", "unloaded"]
    inertia_source: Literal["protocol_average", "least_squares", "model"] = "protocol_average"

    def __post_init__(self):
        if len(self.slopes) < 1:
            raise ConfigError("slopes.value", self.slopes, "at least one slope combination")
        for e, row in enumerate(self.slopes):
            if all(a == 0 for a in row):
                raise ConfigError(f"slopes.value[{e}]", row, "a combination with a non-zero slope")
        for name in ("measure_time", "measure_window", "fit_duration", "drive_bandwidth",
                     "drive_damping", "hold_time", "hold_read_window",
                     "hold_integral_bandwidth"):
            v.positive(f"{name}.value", getattr(self, name))
        if self.measure_window > self.measure_time:
            raise ConfigError("measure_window.value", self.measure_window,
                              f"a window <= measure_time = {self.measure_time} s")
        if self.hold_read_window > self.hold_time:
            raise ConfigError("hold_read_window.value", self.hold_read_window,
                              f"a window <= hold_time = {self.hold_time} s")
        if self.hold_samples < 1:
            raise ConfigError("hold_samples", self.hold_samples, "an integer >= 1")

    @property
    def q0(self) -> np.ndarray:
        """Pose of the inertia experiment [rad]."""
        return np.deg2rad(self.q0_deg)


Vec4 = tuple[float, float, float, float]


@dataclass(frozen=True)
class ControlConfig:
    """Decentralized controller (seed sections 5, 6); see :mod:`ur5_hd.control`.

    The controller runs at the trajectory's ``sample_period`` [s] (zero-order hold; it must
    be a whole number of physics steps), see :attr:`ScenarioConfig.control_period`.
    ``feedforward``: ``report``
    (seed 6.1 with the identified J_i and tau_g) or ``inverse_dynamics`` (rigid multibody
    inverse dynamics). ``torsion``: wave-generator reference from K1 alone (``linear``, the
    seed) or from the inverse K1/K2/K3 curve (``nonlinear``); ``auto`` = linear for report,
    nonlinear for inverse_dynamics. ``friction_compensation`` (true / false / auto): add the model's Coulomb
    friction to the feedforward, smoothed as tanh(v / ``friction_smoothing_speed``) [rad/s at
    the gear output]; ``auto`` = off for report (the seed has none), on for
    inverse_dynamics. ``hold``: torque held over a period = mean of the feedforward over the
    period (``average``) or its start value (``sample``). Feedback (seed 6.3, ``feedback``):
    per-joint discrete LQR with diagonal weights ``lqr_q`` [1] on [q_w, dq_w, q, dq] (SI
    units) and ``lqr_r`` [1] on tau_w; ``link_feedback[i]`` false designs joint i as a rigid
    joint on its motor encoder alone (for a spring mode above the Nyquist frequency). The
    coupled sampled closed loop of the full flexible plant is checked at ``check_points``
    poses along the path; ``stability_check`` says what a pole with |z| >= 1 does."""

    feedforward: Literal["report", "inverse_dynamics"]
    torsion: Literal["auto", "linear", "nonlinear"]
    friction_compensation: Union[Literal["auto"], bool]
    friction_smoothing_speed: Annotated[float, Unit("rad/s")]
    hold: Literal["average", "sample"]
    feedback: bool
    lqr_q: Annotated[tuple[Vec4, Vec4, Vec4, Vec4, Vec4, Vec4], Unit("1")]
    lqr_r: Annotated[Vec6, Unit("1")]
    link_feedback: tuple[bool, bool, bool, bool, bool, bool]
    check_points: int
    stability_check: Literal["error", "warn", "ignore"]

    def __post_init__(self):
        v.positive("friction_smoothing_speed.value", self.friction_smoothing_speed)
        for i, row in enumerate(self.lqr_q):
            for j, x in enumerate(row):
                v.positive(f"lqr_q.value[{i}][{j}]", x, strict=False)
        for i, x in enumerate(self.lqr_r):
            v.positive(f"lqr_r.value[{i}]", x)
        if self.check_points < 1:
            raise ConfigError("check_points", self.check_points, "an integer >= 1")

    @property
    def torsion_mode(self) -> str:
        """The torsion model in force: ``linear`` or ``nonlinear`` (``auto`` resolved)."""
        if self.torsion != "auto":
            return self.torsion
        return "linear" if self.feedforward == "report" else "nonlinear"

    @property
    def compensate_friction(self) -> bool:
        """Whether the feedforward compensates the Coulomb friction (``auto`` resolved)."""
        if self.friction_compensation != "auto":
            return bool(self.friction_compensation)
        return self.feedforward == "inverse_dynamics"


@dataclass(frozen=True)
class SimulationConfig:
    """Closed-loop simulation; see :mod:`ur5_hd.simulation`.

    ``spring``: the native (C) or callback realisation of the K1/K2/K3 curve (same physics).
    ``initial_state``: start on the reference (link angle and speed of the reference at
    t = 0, with the torsion the real K1/K2/K3 curve needs for the feedforward's link torque)
    or at ``rest`` (link on the reference, zero torsion). Steady state is the part of the
    run after the start ramp and the first ``steady_state_after_laps`` [1] laps at speed; it
    must last at least one lap, else metrics.json has ``steady_state: null`` and a warning.
    The run stops as diverged when a joint's tracking error exceeds ``divergence_error``
    [rad], a state is not finite, or MuJoCo raises a warning. ``accuracy``: the physics
    step of every simulation of the run (identification experiments, closed loop):
    ``converged`` (robot.physics.timestep / integrator) or ``fast`` (fast_timestep /
    fast_integrator), see :meth:`RobotConfig.at_accuracy`."""

    spring: Literal["native", "callback"]
    initial_state: Literal["reference", "rest"]
    steady_state_after_laps: Annotated[float, Unit("1")]
    divergence_error: Annotated[float, Unit("rad")]
    accuracy: Literal["converged", "fast"] = "converged"

    def __post_init__(self):
        v.positive("steady_state_after_laps.value", self.steady_state_after_laps, strict=False)
        v.positive("divergence_error.value", self.divergence_error)


@dataclass(frozen=True)
class OutputConfig:
    """Figures, video and report; see :mod:`ur5_hd.outputs`.

    ``figures``: ``ur5-hd simulate`` draws ``figures/`` and ``report.md`` (false: neither,
    like ``--no-plots``; ``ur5-hd plot`` draws them regardless).

    Sizes are in pixels ``[width, height]``; ``figure_size_px`` / ``figure_dpi`` is the
    matplotlib figure size in inches. The video plays at ``video_speed`` times real time
    (1 = real time: frame k shows the run at t = t0 + k video_speed / video_fps [s]).
    ``trace_sample`` is the time step [s] of the polylines drawn in the video (the desired
    path and the flange's actual trace)."""

    figures: bool = True
    figure_size_px: tuple[int, int] = (1500, 1000)
    figure_dpi: int = 100
    video_fps: int = 30
    video_size_px: tuple[int, int] = (640, 480)
    video_camera: str = "overview"
    video_speed: float = 1.0
    video_crf: int = 20
    video_preset: Literal["ultrafast", "superfast", "veryfast", "faster", "fast", "medium",
                          "slow"] = "veryfast"
    trace_sample: Annotated[float, Unit("s")] = 0.01

    def __post_init__(self):
        for name in ("figure_size_px", "video_size_px"):
            for i, n in enumerate(getattr(self, name)):
                if not 16 <= n <= 8192:
                    raise ConfigError(f"{name}[{i}]", n, "a size of 16..8192 pixels")
        for i, n in enumerate(self.video_size_px):
            if n % 2:
                raise ConfigError(f"video_size_px[{i}]", n, "an even number of pixels (H.264)")
        if not 10 <= self.figure_dpi <= 1000:
            raise ConfigError("figure_dpi", self.figure_dpi, "10..1000 dots per inch")
        if not 1 <= self.video_fps <= 240:
            raise ConfigError("video_fps", self.video_fps, "1..240 frames per second")
        v.positive("video_speed", self.video_speed)
        if not 0 <= self.video_crf <= 51:
            raise ConfigError("video_crf", self.video_crf, "an H.264 quality 0..51 (lower = better)")
        v.positive("trace_sample.value", self.trace_sample)


@dataclass(frozen=True)
class ScenarioConfig:
    """A whole run: the robot and every stage of the pipeline."""

    name: str
    robot: RobotConfig
    trajectory: TrajectoryConfig
    ik: IKConfig
    identification: IdentificationConfig
    control: ControlConfig
    simulation: SimulationConfig
    output: OutputConfig = OutputConfig()

    def __post_init__(self):
        if not self.name or any(c in self.name for c in "/\\ "):
            raise ConfigError("name", self.name, "a non-empty name without spaces or slashes")
        # The one place where the physics step of a run is chosen: every stage reads
        # config.robot.physics (frozen dataclass, hence object.__setattr__).
        object.__setattr__(self, "robot", self.robot.at_accuracy(self.simulation.accuracy))

    @property
    def control_period(self) -> float:
        """Controller period [s]: the trajectory's sample period (one reference sample per
        control period, seed section 3: pi/1000 rad per 1 ms sample at a 1 kHz controller)."""
        return self.trajectory.sample_period


def _set_path(raw: dict, dotted: str, value, text: str, root=None) -> None:
    """Set ``raw[a][b]...`` for ``a.b...``; quantities keep their unit (value replaced).

    A number in the path indexes a list, also the list inside a quantity
    (``control.lqr_q.3.2``: row 3, column 2 of the weights). With the dataclass ``root``
    the path may also name a key that is null or absent but has a default in the config
    classes (``robot.payload.mass`` adds a payload; its other fields take their
    defaults); a quantity created so gets its field's unit."""
    parts = dotted.split(".")
    node = raw
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, dict) and "value" in node and "unit" in node \
                and isinstance(node["value"], list) and part.lstrip("-").isdigit():
            node = node["value"]                        # an index into a quantity's list
        if isinstance(node, list):
            try:
                idx = int(part)
                node[idx]
            except (ValueError, IndexError):
                raise ConfigError(".".join(parts[:i + 1]), part,
                                  f"an index 0..{len(node) - 1}") from None
            if last:
                node[idx] = _merge_quantity(node[idx], value)
            else:
                node = node[idx]
            continue
        here = ".".join(parts[:i + 1])
        tp = _field_type(root, here) if root is not None else None
        if isinstance(node, dict) and (part not in node or node[part] is None) and tp is not None:
            if last:
                node[part] = _wrap_unit(tp, value)
                return
            if _dataclass_of(tp) is not None:
                node[part] = {}                         # an optional section, created
        if not isinstance(node, dict) or part not in node:
            known = sorted(node) if isinstance(node, dict) else []
            raise ConfigError(here, text, f"an existing key; known here: {known}")
        if last:
            node[part] = _merge_quantity(node[part], value)
        else:
            node = node[part]


def _dataclass_of(tp):
    """The config dataclass ``tp`` stands for (also inside ``X | None``), else None."""
    tp = _unwrap(tp)
    if dataclasses.is_dataclass(tp):
        return tp
    if typing.get_origin(tp) in (Union, types.UnionType):
        found = [a for a in typing.get_args(tp) if dataclasses.is_dataclass(a)]
        return found[0] if len(found) == 1 else None
    return None


def _unit_of(tp) -> str | None:
    """The unit symbol of a quantity field type (also inside ``X | None``), else None."""
    if typing.get_origin(tp) is Annotated:
        unit = next((m for m in typing.get_args(tp)[1:] if isinstance(m, Unit)), None)
        return unit.symbol if unit else _unit_of(typing.get_args(tp)[0])
    if typing.get_origin(tp) in (Union, types.UnionType):
        units = {u for a in typing.get_args(tp) if (u := _unit_of(a))}
        return units.pop() if len(units) == 1 else None
    return None


def _wrap_unit(tp, value):
    """``value`` for a new key of field type ``tp``: a quantity gets ``{value, unit}``."""
    unit = _unit_of(tp)
    if unit is None or (isinstance(value, dict) and "value" in value):
        return value
    return {"value": value, "unit": unit, "source": "--set"}


def _merge_quantity(old, new):
    if isinstance(old, dict) and "value" in old and not (isinstance(new, dict) and "value" in new):
        out = dict(old)
        out["value"] = new
        return out
    return new


def apply_overrides(raw: dict, overrides: list[str] | tuple[str, ...]) -> dict:
    """Apply ``key=value`` strings (value parsed as YAML) to a raw scenario mapping.

    YAML 1.1 reads ``1e9`` (no dot, no signed exponent) as text; in a ``--set`` value such a
    float-parsable string is taken as the number when the field is numeric (files stay strict,
    see :func:`_convert`). Errors name the ``--set`` item ("from --set ...")."""
    import copy

    raw = copy.deepcopy(raw)
    for item in overrides or ():
        if "=" not in item:
            raise ConfigError("--set", item, "key=value, e.g. control.feedforward=inverse_dynamics")
        key, text = item.split("=", 1)
        key = key.strip()
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            raise ConfigError(key, text, "a YAML value", source=_set_source(item)) from None
        value = _coerce_numbers(_field_type(ScenarioConfig, key), value)
        try:
            _set_path(raw, key, value, text, ScenarioConfig)
        except ConfigError as exc:
            raise ConfigError(exc.key, exc.value, exc.allowed, source=_set_source(item)) from None
    return raw


def _set_source(item: str) -> str:
    return f"from --set {item}"


def _unwrap(tp):
    """``tp`` without ``Annotated`` metadata."""
    while typing.get_origin(tp) is Annotated:
        tp = typing.get_args(tp)[0]
    return tp


def _field_type(cls, dotted: str):
    """The annotated type at ``a.b[.0]...`` below the dataclass ``cls`` (None if unknown)."""
    tp = cls
    for part in dotted.split("."):
        tp = _unwrap(tp)
        if _dataclass_of(tp) is not None:
            tp = _dataclass_of(tp)
        origin = typing.get_origin(tp)
        if dataclasses.is_dataclass(tp):
            hints = typing.get_type_hints(tp, include_extras=True)
            if part not in hints:
                return None
            tp = hints[part]
        elif origin is tuple and part.lstrip("-").isdigit():
            args = typing.get_args(tp)
            if len(args) == 2 and args[1] is Ellipsis:
                tp = args[0]
            elif -len(args) <= int(part) < len(args):
                tp = args[int(part)]
            else:
                return None
        elif origin is dict:
            tp = typing.get_args(tp)[1]
        else:
            return None
    return tp


def _coerce_numbers(tp, value):
    """``value`` with float-parsable strings turned into floats where ``tp`` wants a number
    (for ``--set`` values only: YAML reads ``1e9`` as text)."""
    if tp is None:
        return value
    tp = _unwrap(tp)
    origin = typing.get_origin(tp)
    if isinstance(value, dict) and "value" in value and not dataclasses.is_dataclass(tp) \
            and origin is not dict:
        return {**value, "value": _coerce_numbers(tp, value["value"])}  # a whole quantity
    if tp is float and isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    if origin in (Union, types.UnionType):
        if float in [_unwrap(a) for a in typing.get_args(tp)] and isinstance(value, str):
            return _coerce_numbers(float, value)
        return value
    if origin is tuple and isinstance(value, list):
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return [_coerce_numbers(args[0], x) for x in value]
        if len(args) == len(value):
            return [_coerce_numbers(a, x) for a, x in zip(args, value)]
        return value
    if origin is dict and isinstance(value, dict):
        return {k: _coerce_numbers(typing.get_args(tp)[1], x) for k, x in value.items()}
    if dataclasses.is_dataclass(tp) and isinstance(value, dict):
        hints = typing.get_type_hints(tp, include_extras=True)
        return {k: _coerce_numbers(hints.get(k), x) for k, x in value.items()}
    return value


class Scenario(typing.NamedTuple):
    """A loaded scenario: the validated config and its fully resolved raw mapping."""

    config: ScenarioConfig
    resolved: dict
    path: Path

    @property
    def robot(self) -> RobotConfig:
        return self.config.robot


def required_sections() -> list[str]:
    """Top-level keys a scenario file must have (the others have defaults)."""
    return [f.name for f in dataclasses.fields(ScenarioConfig)
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]


def is_scenario(raw: dict) -> bool:
    """True when the mapping ``raw`` is a scenario (it has a scenario section), not a robot."""
    robot_keys = {f.name for f in dataclasses.fields(RobotConfig)}
    scenario_keys = {f.name for f in dataclasses.fields(ScenarioConfig)}
    return isinstance(raw, dict) and bool(set(raw) & (scenario_keys - robot_keys))


def scenario_robot_file(raw: dict, path: str | Path) -> Path | None:
    """The robot YAML a scenario mapping read from ``path`` names (relative to the file;
    ``ur5.yaml`` next to it when the key is missing), or None when the robot is inline."""
    robot = raw.get("robot", "ur5.yaml")
    if not isinstance(robot, str):
        return None
    rpath = Path(robot)
    return rpath if rpath.is_absolute() else Path(path).parent / rpath


def resolve_raw(path: str | Path | None = None) -> tuple[dict, Path]:
    """Read a scenario file and inline the robot file it names (path relative to it)."""
    path = Path(path or DEFAULT_SCENARIO)
    raw = read_yaml(path)
    rpath = scenario_robot_file(raw, path)
    if rpath is not None:
        if not rpath.is_file():
            reason = "no such file" if not rpath.exists() else "not a file"
            given = raw.get("robot", "<missing: default ur5.yaml next to the scenario>")
            raise ConfigError("robot", given,
                              f"the path of a robot YAML relative to the scenario file ('{rpath}'"
                              f": {reason}); a scenario file needs the sections "
                              f"{required_sections()}, see configs/default.yaml",
                              source=str(path))
        raw["robot"] = read_yaml(rpath)
    return raw, path


def load_scenario(path: str | Path | None = None, overrides: list[str] | None = None,
                  raw: dict | None = None) -> Scenario:
    """Load ``configs/default.yaml`` (or ``path``), inline its robot, apply ``--set``
    overrides and validate everything. An error in a key set by ``--set`` names the
    ``--set`` item, one in the file names the file."""
    if raw is None:
        raw, path = resolve_raw(path)
    else:
        path = Path(path or "<mapping>")
    raw = apply_overrides(raw, overrides or [])
    try:
        cfg = from_mapping(ScenarioConfig, raw)
    except ConfigError as exc:
        raise ConfigError(exc.key, exc.value, exc.allowed,
                          source=_error_source(exc.key, overrides or [], path)) from None
    return Scenario(cfg, raw, Path(path))


def _error_source(key: str, overrides: list[str], path: Path) -> str:
    """Where the value at ``key`` came from: the last ``--set`` item that set it (or a key
    above or below it), else the file ``path``."""
    def norm(k: str) -> str:  # links[2].mass.value -> links.2.mass
        parts = k.replace("[", ".").replace("]", "").split(".")
        return ".".join(p for p in parts if p and p != "value")

    k = norm(key)
    for item in reversed(overrides):
        o = norm(item.split("=", 1)[0].strip())
        if k == o or k.startswith(o + ".") or o.startswith(k + "."):
            return _set_source(item)
    return str(path)
