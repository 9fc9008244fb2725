"""A sweep's definition: the YAML schema, its runs and their validation.

A sweep runs one experiment (or several: one more grid dimension, column ``experiment``) with

* ``set``: overrides every run gets;
* ``grid``: every combination of the listed values;
* ``random``: ``samples`` seeded draws per grid point. Every grid point gets the same draws, so
  that grid points (controllers, payloads) are compared on the same random arms.

Keys are exactly the dotted keys of ``tarek run --set``. Every run's config is validated before
any run starts; an error names the sweep file, the section and the key (or the run).
"""

from __future__ import annotations

import copy
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator

from tarek.config import ExperimentConfig, explain, find_config, read_config_data, read_yaml, set_key, validate
from tarek.errors import ConfigError
from tarek.spec import Strict
from tarek.store.cache import content_hash

__all__ = ["SweepConfig", "Sweep", "Run", "load_sweep", "DISTRIBUTIONS"]

#: name -> (what its list means, how many numbers it takes or None for any)
DISTRIBUTIONS = {
    "uniform": ("[low, high]: uniform on the interval", 2),
    "loguniform": ("[low, high]: uniform in log, low > 0", 2),
    "normal": ("[mean, standard deviation]", 2),
    "integers": ("[low, high]: integers low <= k <= high", 2),
    "choice": ("[value, ...]: one of the values, equally likely", None),
}


class Distribution(Strict):
    """One of ``uniform``, ``loguniform``, ``normal``, ``integers``, ``choice`` with its list."""

    uniform: list[float] | None = None
    loguniform: list[float] | None = None
    normal: list[float] | None = None
    integers: list[int] | None = None
    choice: list[Any] | None = None

    @model_validator(mode="after")
    def _exactly_one(self):
        given = [name for name in DISTRIBUTIONS if getattr(self, name) is not None]
        allowed = "; ".join(f"{name}: {meaning}" for name, (meaning, _) in DISTRIBUTIONS.items())
        if len(given) != 1:
            raise ValueError(f"give exactly one distribution ({allowed})")
        name = given[0]
        values, count = getattr(self, name), DISTRIBUTIONS[name][1]
        if count is not None and len(values) != count:
            raise ValueError(f"{name} takes {DISTRIBUTIONS[name][0]}, got {values}")
        if name == "choice" and not values:
            raise ValueError("choice needs at least one value")
        if name in ("uniform", "loguniform", "integers") and values[0] > values[1]:
            raise ValueError(f"{name}: low {values[0]} is above high {values[1]}")
        if name == "loguniform" and values[0] <= 0:
            raise ValueError(f"loguniform: low must be > 0, got {values[0]}")
        if name == "normal" and values[1] < 0:
            raise ValueError(f"normal: the standard deviation must be >= 0, got {values[1]}")
        return self

    @property
    def name(self) -> str:
        return next(name for name in DISTRIBUTIONS if getattr(self, name) is not None)

    def draw(self, rng: np.random.Generator, samples: int) -> list:
        """``samples`` draws as plain Python values."""
        name, a = self.name, getattr(self, self.name)
        values: np.ndarray
        if name == "uniform":
            values = rng.uniform(a[0], a[1], samples)
        elif name == "loguniform":
            values = np.exp(rng.uniform(np.log(a[0]), np.log(a[1]), samples))
        elif name == "normal":
            values = rng.normal(a[0], a[1], samples)
        elif name == "integers":
            values = rng.integers(a[0], a[1], samples, endpoint=True)
        else:
            return [copy.deepcopy(a[i]) for i in rng.integers(0, len(a), samples)]
        return values.tolist()


class RandomSpec(Strict):
    """Seeded random draws: ``samples`` per grid point."""

    samples: int = Field(..., ge=1, description="draws per grid point")
    seed: int = Field(0, description="seed of the draws (the same seed gives the same runs)", ge=0, lt=2**64)
    keys: dict[str, Distribution] = Field(..., description="dotted key -> distribution")

    @field_validator("keys")
    @classmethod
    def _some(cls, keys):
        if not keys:
            raise ValueError("random.keys needs at least one key")
        return keys


class SweepConfig(Strict):
    """A sweep of experiment runs (``tarek sweep``)."""

    description: str = ""
    experiment: str | list[str] = Field(..., description="shipped config name or path, or a list of them")
    set: dict[str, Any] = Field({}, description="fixed overrides for every run")
    grid: dict[str, list[Any]] = Field({}, description="dotted key -> values; every combination")
    random: RandomSpec | None = Field(None, description="seeded draws per grid point")
    batch_size: int | None = Field(None, ge=1, description="runs per Dask task; null: chosen from the run count")

    @field_validator("experiment")
    @classmethod
    def _experiments(cls, value):
        if isinstance(value, list) and (not value or len(set(value)) != len(value)):
            raise ValueError("experiment: give one config or a list of different configs")
        return value

    @field_validator("grid")
    @classmethod
    def _grid_values(cls, grid):
        for key, values in grid.items():
            if not values:
                raise ValueError(f"grid.{key}: needs at least one value")
        return grid


@dataclass(frozen=True)
class Run:
    """One run of a sweep: its number, its experiment and the values of the varied keys."""

    index: int
    experiment: str
    values: dict[str, Any]


@dataclass
class Sweep:
    """A loaded sweep: its definition, its experiments' data and every run."""

    spec: SweepConfig
    file: Path
    experiments: dict[str, tuple[dict, Path]]  # name as given -> (merged config data, file)
    runs: list[Run]

    @property
    def name(self) -> str:
        return self.file.stem

    @property
    def varied_keys(self) -> list[str]:
        """The columns of the varied keys: ``experiment`` (for a list), the grid's, the random ones."""
        keys = ["experiment"] if isinstance(self.spec.experiment, list) else []
        return keys + list(self.spec.grid) + (list(self.spec.random.keys) if self.spec.random else [])

    @property
    def grid_keys(self) -> list[str]:
        return (["experiment"] if isinstance(self.spec.experiment, list) else []) + list(self.spec.grid)

    def overrides(self, run: Run) -> list[tuple[str, Any]]:
        """(key, value) in the order they are applied: ``set``, then the run's values."""
        return [*self.spec.set.items(), *((k, v) for k, v in run.values.items() if k != "experiment")]

    def config(self, run: Run) -> tuple[ExperimentConfig, Path]:
        """The validated config of ``run`` and its experiment's file."""
        data, file = self.experiments[run.experiment]
        data = copy.deepcopy(data)
        for key, value in self.overrides(run):
            set_key(data, key, value, file)
        return validate(data, file), file

    def identity(self) -> str:
        """A hash of everything that decides the runs (definition and experiments' contents)."""
        parts = [json.dumps(self.spec.model_dump(mode="json"), sort_keys=True)]
        parts += [json.dumps(data, sort_keys=True, default=str) for data, _ in self.experiments.values()]
        return content_hash(parts)

    def resolved(self) -> dict:
        """The sweep as run: its definition with the experiments' files."""
        return {
            **self.spec.model_dump(mode="json"),
            "file": str(self.file),
            "experiment_files": {name: str(file) for name, (_, file) in self.experiments.items()},
        }


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file (or shipped sweep name); every run is validated."""
    file = find_config(path, "sweep_*.yaml")
    data = read_yaml(file)
    if not isinstance(data, dict):
        raise ConfigError(f"{file}: the top level must be a mapping of keys")
    try:
        spec = SweepConfig.model_validate(data)
    except ValidationError as exc:
        raise explain(exc, data, file, SweepConfig) from None
    _no_key_twice(spec, file)
    names = spec.experiment if isinstance(spec.experiment, list) else [spec.experiment]
    experiments = {name: _experiment(name, file) for name in names}
    sweep = Sweep(spec, file, experiments, _runs(spec, names))
    _check_keys(sweep)
    for run in sweep.runs:
        try:
            sweep.config(run)
        except ConfigError as exc:
            given = ", ".join(f"{k}={v!r}" for k, v in run.values.items())
            message = f"{file}: run {run.index} ({given}) is not a valid experiment: {exc}"
            raise ConfigError(message, exc.details) from None
    return sweep


def _experiment(name: str, sweep_file: Path) -> tuple[dict, Path]:
    """An experiment of a sweep: a path relative to the sweep file, else as ``tarek run`` finds it."""
    relative = sweep_file.parent / name
    try:
        return read_config_data(relative if relative.is_file() else name)
    except ConfigError as exc:
        raise ConfigError(f"{sweep_file}: experiment: {exc}") from None


def _no_key_twice(spec: SweepConfig, file: Path) -> None:
    seen: dict[str, str] = {}
    sections = [("set", spec.set), ("grid", spec.grid), ("random.keys", spec.random.keys if spec.random else {})]
    for section, keys in sections:
        for key in keys:
            if key == "experiment":
                raise ConfigError(
                    f"{file}: {section}.experiment: the experiment is chosen by the top-level key experiment"
                )
            if key in seen:
                raise ConfigError(f"{file}: {section}.{key}: also given in {seen[key]}; give a key once")
            seen[key] = section


def _check_keys(sweep: Sweep) -> None:
    """Each key alone, with its first value, on the first experiment: an error names the section."""
    name = next(iter(sweep.experiments))
    data, file = sweep.experiments[name]
    spec = sweep.spec
    first = {**spec.set, **{k: v[0] for k, v in spec.grid.items()}}
    sections = {**{k: "set" for k in spec.set}, **{k: "grid" for k in spec.grid}}
    if spec.random:
        draws = _draws(spec.random)
        first.update({k: v[0] for k, v in draws.items()})
        sections.update({k: "random.keys" for k in spec.random.keys})
    for key, value in first.items():
        trial = copy.deepcopy(data)
        try:
            set_key(trial, key, value, file)
            validate(trial, file)
        except ConfigError as exc:
            message = str(exc).split("invalid configuration:", 1)[-1].strip()
            raise ConfigError(
                f"{sweep.file}: {sections[key]}.{key}: not a valid override of {name} (value {value!r}): {message}"
            ) from None


def _draws(random: RandomSpec) -> dict[str, list]:
    rng = np.random.default_rng(random.seed)
    return {key: dist.draw(rng, random.samples) for key, dist in random.keys.items()}


def _runs(spec: SweepConfig, experiments: list[str]) -> list[Run]:
    grid = [("experiment", experiments)] if isinstance(spec.experiment, list) else []
    grid += list(spec.grid.items())
    draws = _draws(spec.random) if spec.random else {}
    samples = spec.random.samples if spec.random else 1
    runs: list[Run] = []
    for point in itertools.product(*(values for _, values in grid)):
        values = dict(zip((k for k, _ in grid), point, strict=True))
        experiment = values.get("experiment", experiments[0])
        for i in range(samples):
            runs.append(Run(len(runs), experiment, {**values, **{k: v[i] for k, v in draws.items()}}))
    return runs
