"""The sweep spec (``ur5-hd sweep SPEC.yaml``): a pydantic model, validated like the configs.

.. code-block:: yaml

    name: robustness
    scenario: ../default.yaml          # optional, relative to the spec; default configs/default.yaml
    set: [trajectory.laps=2]           # optional --set items for every run
    grid:                              # full factorial over these lists
      control.feedforward: [report, inverse_dynamics]
    random:                            # `samples` seeded draws, combined with every grid point
      robot.payload.mass: {distribution: uniform, low: 0.0, high: 5.0}
      stiffness:                       # one draw applied to several keys (each scaled)
        keys: [robot.gears.HFUS-20.K1, robot.gears.HFUS-14.K1]
        distribution: uniform
        low: 0.8
        high: 1.2
        scale: true
    samples: 16
    seed: 0
    accuracy: fast                     # converged | fast: simulation.accuracy of every run

A parameter's name is its ``--set`` key, or any name when ``keys:`` lists the keys it sets
(all to the same draw). ``scale: true`` multiplies each key's base value (the scenario's
value after ``set``) by the draw. Distributions: ``uniform`` (low, high), ``loguniform``
(0 < low < high: log-uniform), ``normal`` (mean, std), ``lognormal`` (median, sigma: ln x
is normal with mean ln median and standard deviation sigma), ``values`` (an explicit list:
each draw picks one, equally likely). A grid parameter is a list of values, or
``{keys: [...], values: [...], scale: true|false}``.

Every error is a :class:`~ur5_hd.errors.ConfigError` naming the key, the value and what
is allowed (one line ``error: ...`` in the CLI); its JSON Schema is
``configs/schema/sweep.schema.json`` (``ur5-hd schema sweep``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ur5_hd.errors import ConfigError

#: A value of a config key (a number, text, true/false, or a list such as a centre [x, y])
Scalar = Any


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RandomParam(_Strict):
    """One randomly drawn parameter: ``samples`` draws from its distribution."""

    keys: list[str] | None = Field(None, min_length=1,
                                   description="--set keys given this draw (default: the name)")
    distribution: Literal["uniform", "loguniform", "normal", "lognormal"] | None = Field(
        None, description="omit with values:")
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = Field(None, ge=0)
    median: float | None = Field(None, gt=0)
    sigma: float | None = Field(None, ge=0)
    values: list[Scalar] | None = Field(None, min_length=1,
                                        description="explicit values, drawn equally likely")
    scale: bool = Field(False, description="multiply each key's base value by the draw")

    @model_validator(mode="after")
    def _parameters(self):
        need = {"uniform": ("low", "high"), "loguniform": ("low", "high"),
                "normal": ("mean", "std"), "lognormal": ("median", "sigma"), None: ("values",)}
        kind = self.distribution
        if kind is not None and self.values is not None:
            raise ValueError("either distribution: or values:, not both")
        given = {k for k in ("low", "high", "mean", "std", "median", "sigma", "values")
                 if getattr(self, k) is not None}
        missing = [k for k in need[kind] if k not in given]
        extra = sorted(given - set(need[kind]))
        what = f"distribution {kind}" if kind else "values:"
        if missing:
            raise ValueError(f"{what} needs {', '.join(need[kind])} (missing {', '.join(missing)})")
        if extra:
            raise ValueError(f"{what} takes only {', '.join(need[kind])}, not {', '.join(extra)}")
        if kind in ("uniform", "loguniform") and not self.low < self.high:
            raise ValueError(f"low < high (got low {self.low}, high {self.high})")
        if kind == "loguniform" and not self.low > 0:
            raise ValueError(f"loguniform needs low > 0 (got {self.low})")
        if self.scale and self.values is not None and not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in self.values):
            raise ValueError("scale: true needs numeric values")
        return self


class GridParam(_Strict):
    """One grid parameter written as a mapping (several keys, or scaled values)."""

    keys: list[str] | None = Field(None, min_length=1)
    values: list[Scalar] = Field(min_length=1)
    scale: bool = False

    @model_validator(mode="after")
    def _numeric_when_scaled(self):
        if self.scale and not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                  for v in self.values):
            raise ValueError("scale: true needs numeric values")
        return self


class SweepSpec(_Strict):
    """A sweep: the runs are the full-factorial ``grid`` times ``samples`` random draws."""

    name: str = Field(pattern=r"^[A-Za-z0-9_.+-]+$",
                      description="a name without spaces or slashes (the default folder)")
    scenario: str | None = Field(None, description="scenario YAML relative to the spec "
                                                   "(default configs/default.yaml)")
    set: list[str] = Field(default_factory=list, description="--set items for every run")
    grid: dict[str, Union[list[Scalar], GridParam]] = Field(default_factory=dict)
    random: dict[str, RandomParam] = Field(default_factory=dict)
    samples: int = Field(0, ge=0, description="random draws per grid point")
    seed: int = Field(0, ge=0)
    accuracy: Literal["converged", "fast"] | None = Field(
        None, description="simulation.accuracy of every run (default: the scenario's)")

    @model_validator(mode="after")
    def _shape(self):
        for item in self.set:
            if "=" not in item:
                raise ValueError(f"set item {item!r} must be key=value")
        if self.random and self.samples < 1:
            raise ValueError("random: parameters need samples >= 1")
        if not self.random and self.samples:
            raise ValueError("samples > 0 needs random: parameters")
        for name, g in self.grid.items():
            if isinstance(g, list) and not g:
                raise ValueError(f"grid.{name} needs at least one value")
        both = set(self.grid) & set(self.random)
        if both:
            raise ValueError(f"{sorted(both)[0]} is both a grid and a random parameter")
        keys = [k for _, ks in self.parameters() for k in ks]
        dup = sorted({k for k in keys if keys.count(k) > 1})
        if dup:
            raise ValueError(f"key {dup[0]} is set by two parameters")
        if not self.grid and not self.random:
            raise ValueError("a sweep needs grid: or random: parameters")
        return self

    def parameters(self) -> list[tuple[str, list[str]]]:
        """(name, --set keys) of every parameter: grid first, then random, in spec order."""
        out = []
        for name, g in self.grid.items():
            out.append((name, list(g.keys) if isinstance(g, GridParam) and g.keys else [name]))
        for name, r in self.random.items():
            out.append((name, list(r.keys) if r.keys else [name]))
        return out

    @property
    def n_grid(self) -> int:
        """Grid points [1] (1 without a grid)."""
        return math.prod(len(g.values if isinstance(g, GridParam) else g)
                         for g in self.grid.values()) if self.grid else 1

    @property
    def n_runs(self) -> int:
        """Runs [1]: grid points x max(samples, 1)."""
        return self.n_grid * max(self.samples, 1)


def _error(exc: ValidationError, source: str) -> ConfigError:
    """The first pydantic error as a ConfigError naming the dotted key, the value and what
    is allowed."""
    e = exc.errors(include_url=False)[0]
    loc = [str(x) for x in e.get("loc", ()) if not str(x).startswith(("list[", "GridParam",
                                                                        "function-"))]
    key = ".".join(loc) or "spec"
    msg = e.get("msg", "a valid value")
    msg = msg[len("Value error, "):] if msg.startswith("Value error, ") else msg
    if e.get("type") == "extra_forbidden":
        msg = "a known key: " + ", ".join(_known(loc))
    return ConfigError(key, e.get("input"), msg, source=source)


def _known(loc: list[str]) -> list[str]:
    model: Any = SweepSpec
    if len(loc) >= 3 and loc[0] in ("random", "grid"):
        model = RandomParam if loc[0] == "random" else GridParam
    return list(model.model_fields)


def parse_spec(data: Any, source: str = "<spec>") -> SweepSpec:
    """Validate a spec mapping; ConfigError (naming ``source``) on the first problem."""
    if not isinstance(data, dict):
        raise ConfigError("spec", data, "a YAML mapping with keys " + ", ".join(SweepSpec.model_fields),
                          source=source)
    try:
        return SweepSpec.model_validate(data)
    except ValidationError as exc:
        raise _error(exc, source) from None


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate the spec file ``path`` (see :func:`parse_spec`)."""
    from ur5_hd.config import read_yaml

    return parse_spec(read_yaml(path), str(path))


def scenario_path(spec: SweepSpec, spec_path: str | Path | None) -> Path | None:
    """The scenario file of ``spec`` (relative to the spec file), or None for the default."""
    if spec.scenario is None:
        return None
    p = Path(spec.scenario)
    return p if p.is_absolute() or spec_path is None else Path(spec_path).parent / p
