"""A campaign spec: a base config, what varies over its runs, and how each run is drawn.

Each entry of ``vary`` is a config key (dotted, as ``--set`` takes it) and one
distribution: ``uniform: [low, high]``, ``normal: [mean, std]`` (scalars, or lists for a
vector key, per component), ``choice: [a, b, ...]`` (random), ``grid: {low, high, num}``
(evenly spaced, per component, their product) or ``values: [a, b, ...]`` (explicit). The
grids and value lists are deterministic: run i takes point i mod P of their product (P
points, the first key slowest), so ``runs`` is a multiple of P. The random keys draw from
``default_rng([seed, i])`` in spec order, then the run's noise seed: a run is reproducible
from its index and the campaign seed alone, whatever the number of runs or chunks.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..config.experiment import parse_config
from ..core.errors import ConfigError, FdiError
from ..core.schema import Section, format_value, number
from ..io.yaml import read_mapping_file, read_yaml_file, set_key
from ..sim.experiment import Config
from ..sim.setup import SCENARIOS

__all__ = [
    "FAULTY",
    "MAX_CHUNKS",
    "MAX_RUNS",
    "CampaignSpec",
    "Detectability",
    "Vary",
    "load_campaign",
]

DISTRIBUTIONS = ("uniform", "normal", "choice", "grid", "values")
FAULTY = ("fault", "accommodated")  # the scenarios with a fault: the rows of the detection rates
# a draw of the noise seed: below 2**31 so any consumer of an int32 seed takes it
SEED_RANGE = 2**31 - 1


@dataclasses.dataclass(frozen=True)
class Vary:
    """One varied key. kind: one of DISTRIBUTIONS; a, b: (low, high) or (mean, std) (d,)
    arrays, d = 0 for a scalar key; options: choice/values entries, or the grid's points."""

    key: str
    kind: str
    a: np.ndarray | None = None
    b: np.ndarray | None = None
    options: tuple[Any, ...] = ()

    @property
    def deterministic(self) -> bool:
        return self.kind in ("grid", "values")

    def sample(self, rng: np.random.Generator) -> Any:
        """A random draw (uniform, normal, choice), as a YAML value."""
        if self.kind == "choice":
            return copy.deepcopy(self.options[int(rng.integers(len(self.options)))])
        assert self.a is not None and self.b is not None
        x = rng.uniform(self.a, self.b) if self.kind == "uniform" else rng.normal(self.a, self.b)
        return _yaml(x)

    def checks(self) -> list[Any]:
        """The values that must each make a valid config: bounds, means, every option."""
        if self.kind == "uniform":
            return [_yaml(self.a), _yaml(self.b)]
        if self.kind == "normal":
            return [_yaml(self.a)]
        return list(self.options)


@dataclasses.dataclass(frozen=True)
class Detectability:
    """The minimum detectable bias per posture of a 2-joint posture grid (docs/campaigns.md).
    directions (k, m); window [s]; max_bias [N]; tolerance: relative."""

    directions: np.ndarray
    window: float = 0.2
    max_bias: float = 100.0
    tolerance: float = 0.02


@dataclasses.dataclass(frozen=True)
class CampaignSpec:
    """A parsed campaign: the base config's raw mapping (with the fixed ``set`` overrides
    applied), what varies, and how the work is cut (``chunk`` runs per task)."""

    name: str
    path: str | None
    base_path: str
    base_data: dict[str, Any]
    runs: int
    seed: int
    scenarios: tuple[str, ...]
    vary: tuple[Vary, ...]
    chunk: int
    ideal: bool
    detectability: Detectability | None
    fingerprint: str  # sha256 of everything that decides the results
    # (path, sha256) of each file the results come from: the spec, its base config, the URDF
    inputs: tuple[tuple[str, str], ...] = ()

    @property
    def points(self) -> int:
        """P: the number of points of the grids and value lists together."""
        return math.prod(len(v.options) for v in self.vary if v.deterministic)

    @property
    def chunks(self) -> int:
        return -(-self.runs // self.chunk)

    def chunk_runs(self, c: int) -> range:
        return range(c * self.chunk, min((c + 1) * self.chunk, self.runs))

    def draw(self, index: int) -> tuple[dict[str, Any], int]:
        """The varied values of run ``index`` (key -> YAML value) and its noise seed."""
        if not 0 <= index < self.runs:
            raise FdiError(f"campaign: run {index} is not in 0..{self.runs - 1}")
        values: dict[str, Any] = {}
        rest = index % self.points
        for v in reversed([v for v in self.vary if v.deterministic]):
            rest, i = divmod(rest, len(v.options))
            values[v.key] = copy.deepcopy(v.options[i])
        rng = np.random.default_rng([self.seed, index])
        for v in self.vary:
            if not v.deterministic:
                values[v.key] = v.sample(rng)
        noise_seed = int(rng.integers(SEED_RANGE))
        return {v.key: values[v.key] for v in self.vary}, noise_seed

    def config(self, index: int) -> tuple[Config, dict[str, Any], int]:
        """The config of run ``index``, with its varied values and noise seed."""
        values, seed = self.draw(index)
        data = copy.deepcopy(self.base_data)
        if "simulation.seed" not in values:
            set_key(data, "simulation.seed", seed)
        for key, value in values.items():
            set_key(data, key, value)
        return self.parse(data), values, seed

    def parse(self, data: dict[str, Any]) -> Config:
        base = Path(self.base_path)
        cfg = parse_config(data, name=base.stem, base=base.parent)
        return dataclasses.replace(cfg, path=self.base_path)


def _yaml(x: Any) -> Any:
    a = np.asarray(x, dtype=float)
    return float(a) if a.ndim == 0 else [float(v) for v in a]


def _pair(sec: Section, kind: str) -> tuple[np.ndarray, np.ndarray]:
    key = sec.key(kind)
    value = sec.raw(kind)
    if not isinstance(value, list) or len(value) != 2:
        raise ConfigError(f"{key}: got {format_value(value)}, expected [low, high] or [mean, std]")
    a, b = value
    if isinstance(a, list) != isinstance(b, list) or (
        isinstance(a, list) and (len(a) != len(b) or not a)
    ):
        raise ConfigError(
            f"{key}: got {format_value(value)}, expected two numbers or two lists of equal length"
        )
    lo = np.array([number(x, f"{key}[0]") for x in (a if isinstance(a, list) else [a])])
    hi = np.array([number(x, f"{key}[1]") for x in (b if isinstance(b, list) else [b])])
    if not isinstance(a, list):
        lo, hi = lo.reshape(()), hi.reshape(())
    if kind == "uniform" and np.any(lo > hi):
        raise ConfigError(f"{key}: got low {_yaml(lo)} above high {_yaml(hi)}")
    if kind == "normal" and np.any(hi < 0):
        raise ConfigError(f"{key}: got std {_yaml(hi)}, expected std >= 0")
    return lo, hi


def _grid(sec: Section) -> tuple[Any, ...]:
    g = sec.section("grid")
    vector = isinstance(g.data.get("low"), list)
    d = len(g.data["low"]) if vector else 1
    if d == 0:
        raise ConfigError(f"{g.key('low')}: got [], expected a number or a non-empty list")
    lo = g.vector("low", d, broadcast=not vector)
    hi = g.vector("high", d)
    num = g.raw("num")
    nums = num if isinstance(num, list) else [num] * d
    if len(nums) != d or any(isinstance(k, bool) or not isinstance(k, int) or k < 1 for k in nums):
        raise ConfigError(
            f"{g.key('num')}: got {format_value(num)}, expected a positive integer or a list of {d}"
        )
    g.done()
    axes = [np.linspace(lo[i], hi[i], nums[i]) for i in range(d)]
    mesh = np.meshgrid(*axes, indexing="ij")
    pts = np.stack([m.ravel() for m in mesh], axis=1)
    return tuple(_yaml(p) if vector else float(p[0]) for p in pts)


def _vary(key: str, value: Any, where: str) -> Vary:
    if not isinstance(value, dict) or len(value) != 1:
        raise ConfigError(
            f"{where}: got {format_value(value)}, expected one of "
            f"{{{', '.join(f'{d}: ...' for d in DISTRIBUTIONS)}}}"
        )
    (kind,) = value
    sec = Section(value, where)
    if kind not in DISTRIBUTIONS:
        raise ConfigError(
            f"{where}: got distribution {kind!r}, expected one of {', '.join(DISTRIBUTIONS)}"
        )
    if kind in ("uniform", "normal"):
        a, b = _pair(sec, kind)
        return Vary(key, kind, a, b)
    if kind == "grid":
        return Vary(key, kind, options=_grid(sec))
    options = sec.raw(kind)
    if not isinstance(options, list) or not options:
        raise ConfigError(f"{sec.key(kind)}: got {format_value(options)}, expected a list")
    return Vary(key, kind, options=tuple(options))


def _detectability(sec: Section, m: int) -> Detectability:
    d = sec.raw("directions")
    key = sec.key("directions")
    ok = isinstance(d, list) and d and all(isinstance(r, list) and len(r) == m for r in d)
    if not ok:
        raise ConfigError(f"{key}: got {format_value(d)}, expected a list of {m}-vectors")
    dirs = np.array([[number(x, f"{key}[{i}]") for x in r] for i, r in enumerate(d)])
    if np.any(np.linalg.norm(dirs, axis=1) == 0):
        raise ConfigError(f"{key}: got a zero direction, expected nonzero vectors")
    out = Detectability(
        dirs,
        sec.number("window", 0.2, positive=True),
        sec.number("max_bias", 100.0, positive=True),
        sec.number("tolerance", 0.02, positive=True),
    )
    sec.done()
    return out


MAX_RUNS = 1_000_000  # runs of one campaign (each in every scenario)
MAX_CHUNKS = 100_000  # tasks of one campaign: each a few ms of the scheduler's time


def _fingerprint(raw: Any, base_data: Any, inputs: tuple[tuple[str, str], ...]) -> str:
    blob = json.dumps(
        {"spec": raw, "base": base_data, "fdi": __version__, "inputs": [h for _, h in inputs]},
        sort_keys=True,
    )
    return hashlib.sha256(blob.encode()).hexdigest()


def _file_hashes(paths: Sequence[Path]) -> tuple[tuple[str, str], ...]:
    """(path, sha256 of its bytes) of each file a campaign's results come from."""
    out = []
    for path in paths:
        try:
            out.append((str(path), hashlib.sha256(path.read_bytes()).hexdigest()))
        except OSError as exc:
            raise ConfigError(f"{path}: cannot be read: {exc.strerror or exc}") from None
    return tuple(out)


def load_campaign(path: str | os.PathLike[str]) -> CampaignSpec:
    """Read and validate a campaign spec; every varied key is checked against the base
    config at its bounds (or mean, or every option), as a ``--set`` of it would be."""
    p = Path(path)
    raw = read_yaml_file(p)
    top = Section(raw, "", p.parent.resolve())
    base_name = top.string("base")
    base_path = (p.parent / str(base_name)).resolve()
    try:
        base_data = read_mapping_file(base_path)
    except FdiError as exc:
        raise ConfigError(f"base: {exc}") from None
    fixed = top.raw("set", {}) or {}
    if not isinstance(fixed, dict):
        raise ConfigError(f"set: got {format_value(fixed)}, expected a mapping of key: value")
    for key, value in fixed.items():
        set_key(base_data, str(key), value)
    spec_base = CampaignSpec(
        p.stem, str(p), str(base_path), base_data, 1, 0, SCENARIOS, (), 1, False, None, ""
    )
    try:
        base_cfg = spec_base.parse(copy.deepcopy(base_data))
    except FdiError as exc:
        raise ConfigError(f"base: {base_path.name}: {exc}") from None
    vary_raw = top.raw("vary", {}) or {}
    if not isinstance(vary_raw, dict):
        raise ConfigError(f"vary: got {format_value(vary_raw)}, expected a mapping")
    vary = tuple(_vary(str(k), v, f"vary.{k}") for k, v in vary_raw.items())
    for v in vary:
        for value in v.checks():
            data = copy.deepcopy(base_data)
            try:
                set_key(data, v.key, value)
                spec_base.parse(data)
            except FdiError as exc:
                raise ConfigError(f"vary.{v.key}: {format_value(value)}: {exc}") from None
    points = math.prod(len(v.options) for v in vary if v.deterministic)
    runs = top.integer("runs", points, minimum=1)
    if runs > MAX_RUNS:
        raise ConfigError(f"runs: got {runs}, expected at most {MAX_RUNS} runs in one campaign")
    if runs % points:
        raise ConfigError(
            f"runs: got {runs}, expected a multiple of the {points} points of the grids and "
            "value lists in vary"
        )
    scenarios = top.strings("scenarios", list(SCENARIOS))
    if not scenarios:
        raise ConfigError(f"scenarios: got [], expected some of {', '.join(SCENARIOS)}")
    for s in scenarios:
        if s not in SCENARIOS:
            raise ConfigError(f"scenarios: got {s!r}, expected some of {', '.join(SCENARIOS)}")
    det_sec = top.section("detectability", required=False)
    detect = None
    if det_sec.data:
        grid = [v for v in vary if v.key == "initial.q" and v.kind == "grid"]
        if base_cfg.n != 2 or not grid:
            raise ConfigError(
                "detectability: needs initial.q varied on a grid of a 2-joint arm; got "
                f"n = {base_cfg.n} and initial.q {'on a grid' if grid else 'not on a grid'}"
            )
        detect = _detectability(det_sec, base_cfg.m)
    chunk = top.integer("chunk", 10, minimum=1)
    if -(-runs // chunk) > MAX_CHUNKS:
        raise ConfigError(
            f"chunk: {chunk} runs per task make {-(-runs // chunk)} tasks of {runs} runs, "
            f"expected at most {MAX_CHUNKS}: a larger chunk"
        )
    inputs = _file_hashes(base_cfg.robot.files)  # the spec and base are in the fingerprint
    spec = dataclasses.replace(
        spec_base,
        runs=runs,
        seed=top.integer("seed", 0),
        scenarios=tuple(dict.fromkeys(scenarios)),
        vary=vary,
        chunk=chunk,
        ideal=top.boolean("ideal", False),
        detectability=detect,
        fingerprint=_fingerprint(raw, base_data, inputs),
        inputs=inputs,
    )
    top.done()
    return spec
