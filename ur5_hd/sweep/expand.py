"""The runs of a sweep spec: the full-factorial grid times ``samples`` seeded random draws.

Run ``index = grid_point * max(samples, 1) + sample``; the grid is enumerated with its
first parameter varying slowest. Parameter ``j`` of ``random`` (spec order) draws its
``samples`` values from its own stream ``numpy.random.default_rng([seed, j])``, so every
value is a function of the spec alone (never of the execution order, the backend or the
worker count), and the same draw ``sample`` is used at every grid point (common random
numbers: the grid's schemes are compared on the same perturbed arms).

Each run is a list of ``--set`` items: the spec's ``set``, ``simulation.accuracy`` when the
spec names one, then one item per key of every parameter (a ``scale: true`` parameter
multiplies the key's base value: the scenario's value after ``set``).
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ur5_hd.errors import ConfigError
from ur5_hd.sweep.spec import GridParam, RandomParam, SweepSpec


class Run(NamedTuple):
    """One run of a sweep.

    Attributes:
        index: Row index [1] (grid_point * max(samples, 1) + sample).
        grid_point: Index of its grid point [1].
        sample: Index of its random draw [1] (0 without random parameters).
        values: Parameter name -> its value (the factor for ``scale: true``).
        overrides: The run's ``--set`` items.
    """

    index: int
    grid_point: int
    sample: int
    values: dict
    overrides: tuple


def _walk(raw: dict, key: str):
    node = raw
    for part in key.split("."):
        if isinstance(node, dict) and "value" in node and "unit" in node \
                and isinstance(node["value"], list) and part.lstrip("-").isdigit():
            node = node["value"]
        if isinstance(node, list) and part.lstrip("-").isdigit() and -len(node) <= int(part) < len(node):
            node = node[int(part)]
        elif isinstance(node, dict) and part in node:
            node = node[part]
        else:
            return None
    if isinstance(node, dict) and "value" in node:
        node = node["value"]
    return node


def base_value(scenario: str | Path | None, key: str, set_items=()) -> float:
    """The number at ``--set`` key ``key`` of the scenario file (None: configs/default.yaml)
    after the ``set_items`` (a quantity's value); ConfigError when it is not a number."""
    from ur5_hd.config import ScenarioConfig, apply_overrides, resolve_raw

    raw = apply_overrides(resolve_raw(scenario)[0], list(set_items), ScenarioConfig)
    value = _walk(raw, key)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(key, value, "a number in the scenario for scale: true (the base value "
                                      "the draw multiplies)")
    return float(value)


def draw(param: RandomParam, n: int, rng: np.random.Generator) -> list:
    """``n`` draws of one random parameter."""
    kind = param.distribution
    if kind == "uniform":
        x = rng.uniform(param.low, param.high, n)
    elif kind == "loguniform":
        x = np.exp(rng.uniform(np.log(param.low), np.log(param.high), n))
    elif kind == "normal":
        x = rng.normal(param.mean, param.std, n)
    elif kind == "lognormal":
        x = rng.lognormal(np.log(param.median), param.sigma, n)
    else:
        return [param.values[i] for i in rng.integers(0, len(param.values), n)]
    return [float(v) for v in x]


def _item(key: str, value, scale: bool, base: dict) -> str:
    v = base[key] * value if scale else value
    return f"{key}={json.dumps(v)}"


def expand(spec: SweepSpec, scenario: str | Path | None = None) -> list[Run]:
    """Every run of ``spec`` on the scenario file ``scenario`` (None: the default)."""
    params = dict(spec.parameters())
    scaled = [(n, params[n]) for n, g in spec.grid.items() if isinstance(g, GridParam) and g.scale]
    scaled += [(n, params[n]) for n, r in spec.random.items() if r.scale]
    base = {k: base_value(scenario, k, spec.set) for _, ks in scaled for k in ks}
    head = list(spec.set) + ([f"simulation.accuracy={spec.accuracy}"] if spec.accuracy else [])
    grid_names = list(spec.grid)
    grid_values = [g.values if isinstance(g, GridParam) else g for g in spec.grid.values()]
    grid_scale = [isinstance(g, GridParam) and g.scale for g in spec.grid.values()]
    points = list(itertools.product(*grid_values)) if grid_names else [()]
    n_s = max(spec.samples, 1)
    draws = {name: draw(r, spec.samples, np.random.default_rng([spec.seed, j]))
             for j, (name, r) in enumerate(spec.random.items())}
    runs = []
    for g, point in enumerate(points):
        for s in range(n_s):
            values, items = {}, list(head)
            for name, v, sc in zip(grid_names, point, grid_scale):
                values[name] = v
                items += [_item(k, v, sc, base) for k in params[name]]
            for name, r in spec.random.items():
                v = draws[name][s]
                values[name] = v
                items += [_item(k, v, r.scale, base) for k in params[name]]
            runs.append(Run(g * n_s + s, g, s, values, tuple(items)))
    return runs


def check_keys(spec: SweepSpec, scenario: str | Path | None = None) -> None:
    """Before any computing: every parameter key is a ``--set`` key of the scenario and
    every grid point (random parameters at their base values) loads; ConfigError else."""
    from ur5_hd.config import ScenarioConfig, apply_overrides, load_scenario, resolve_raw
    from ur5_hd.config.overrides import type_path
    from ur5_hd.config.quantities import field_type

    raw = apply_overrides(resolve_raw(scenario)[0], list(spec.set), ScenarioConfig)
    for name, keys in spec.parameters():
        for k in keys:
            if field_type(ScenarioConfig, type_path(raw, k.split("."))) is None:
                raise ConfigError(f"sweep parameter {name}", k, "a --set key of the scenario "
                                  "(e.g. control.feedforward, robot.links.2.mass, "
                                  "robot.gears.HFUS-20.K1)")
    randoms = {k for n, _ in spec.random.items() for k in dict(spec.parameters())[n]}
    for run in expand(spec, scenario):
        if run.sample:          # each grid point once, with its first draw
            continue
        try:
            load_scenario(scenario, list(run.overrides))
        except ConfigError as exc:
            if not _is_random_key(exc.key, randoms):
                raise
            # a drawn value outside the allowed range: that run's row says so (invalid)


def _is_random_key(key: str, randoms: set[str]) -> bool:
    """Whether the ConfigError ``key`` (e.g. ``robot.payload.mass.value``) is one that a
    random parameter sets."""
    k = key.replace("[", ".").replace("]", "")
    k = ".".join(p for p in k.split(".") if p and p != "value")
    return any(k == r or k.startswith(r + ".") for r in randoms)
