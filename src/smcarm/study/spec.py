"""Sweep specifications: which scenario fields vary, by which law, over how many samples.

A specification comes from the scenario's ``[sweep]`` table and from the command line
(``--vary PATH=LAW``, repeatable, ``--samples``, ``--seed``, ``--controller``); the
command line wins: ``--vary`` laws replace the table's ``[sweep.vary]`` (its
``[sweep.set]`` still applies), the other options their keys::

    [sweep]
    samples = 200                    # random draws (per grid point, with grid laws)
    seed = 1
    controllers = ["smc", "afstsmc"] # default: all of the scenario's
    [sweep.vary]
    "arm.masses[1]" = "uniform(1.2, 1.8)"           # one element of a per-joint list
    "friction.coulomb" = "truncnormal(6, 1, 0, 12)" # a scalar law: every joint, one value
    [sweep.set]
    "disturbance.kind" = "noise"                    # fixed for every sample of the sweep

Laws (`LAWS`): ``uniform(a, b)``, ``log_uniform(a, b)``, ``normal(mu, sigma)``,
``truncnormal(mu, sigma, lo, hi)``, ``lognormal(mu, sigma)`` (of ln x), ``choice(v1, v2,
...)`` and ``grid(a, b, n)``; grid laws combine as a full factorial, each grid point
getting ``samples`` random draws of the other laws.

Samples are drawn before anything runs, each parameter from its own generator seeded by
``(seed, crc32(path))``: the design depends on the specification only -- not on chunks,
workers or the order of the paths -- and every controller sees the same samples
(common random numbers).

Everything is checked before a run starts: the keys of the table, each path against the
scenario (with a did-you-mean), and each law against its field by building the scenario
at the law's bounds -- a normal law on a mass can produce a negative mass, so it is
refused with a hint to truncate it.
"""

from __future__ import annotations

import copy
import difflib
import itertools
import math
import re
import tomllib
import zlib
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from smcarm.scenario.schema import Scenario, ScenarioError, from_dict
from smcarm.study import runner

#: Fields that cannot vary within one sweep: a batch shares one setting and horizon, one
#: metrics grid and one reference kind (its packed size); the rest are not physics.
FIXED = {
    "simulation": "one compiled batch shares one simulation setting and horizon; compare "
                  "settings in separate sweeps (--set)",
    "metrics": "the metric columns must mean the same in every row",
    "outputs": "outputs do not change a run",
    "name": "names do not change a run",
    "description": "descriptions do not change a run",
    "reference.kind": "one batch packs one kind of reference",
}
_BIG = 1e300  # stands for the infinite end of an unbounded law when probing a field
#: Samples of one sweep at most (grid points × random draws), and of a grid law.
MAX_DESIGN = 1_000_000


def max_workers() -> int:
    """Local worker processes at most: 8 per core of this machine (at least 8)."""
    import os
    return max(8, 8 * (os.cpu_count() or 1))


def check_workers(workers, where: str = "--workers"):
    """``workers`` (None, or a whole number between 1 and `max_workers`), or SpecError."""
    if workers is None:
        return None
    prefix = f"{where} " if where else ""
    if isinstance(workers, bool) or not isinstance(workers, int) or not \
            1 <= workers <= max_workers():
        raise SpecError(f"{prefix}must be a whole number between 1 and {max_workers()} (local "
                        f"worker processes: 8 per core of this machine), got {workers!r}")
    return workers


class SpecError(ScenarioError):
    """A sweep or tuning specification that cannot run; the message is one line."""


# -- laws ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Law:
    """A distribution over one field; subclasses say how to draw and where its bounds are."""

    name: ClassVar[str] = ""
    grid: ClassVar[bool] = False       # a grid law: its points, not draws
    unbounded: ClassVar[bool] = False  # its support reaches an infinite end

    args: tuple = ()

    @property
    def text(self) -> str:
        return f"{self.name}({', '.join(_fmt(a) for a in self.args)})"

    def draw(self, rng: np.random.Generator, n: int) -> list:
        raise NotImplementedError

    def probes(self) -> list[tuple[Any, str]]:
        """Values the law can produce (or approach), each with what it is."""
        raise NotImplementedError


def _scipy(dist, rng, n) -> list:
    return [float(x) for x in dist.rvs(size=n, random_state=rng)]


@dataclass(frozen=True)
class Uniform(Law):
    name = "uniform"

    def __post_init__(self):
        a, b = _numbers(self, 2)
        if not a < b:
            raise ValueError(f"{self.text}: needs a < b")

    def draw(self, rng, n):
        from scipy import stats
        a, b = self.args
        return _scipy(stats.uniform(loc=a, scale=b - a), rng, n)

    def probes(self):
        a, b = self.args
        return [(a, "its lower bound"), (b, "its upper bound"), ((a + b) / 2, "its midpoint")]


@dataclass(frozen=True)
class LogUniform(Law):
    name = "log_uniform"

    def __post_init__(self):
        a, b = _numbers(self, 2)
        if not 0 < a < b:
            raise ValueError(f"{self.text}: needs 0 < a < b")

    def draw(self, rng, n):
        from scipy import stats
        return _scipy(stats.loguniform(*self.args), rng, n)

    def probes(self):
        a, b = self.args
        return [(a, "its lower bound"), (b, "its upper bound"), (math.sqrt(a * b), "its median")]


@dataclass(frozen=True)
class Normal(Law):
    name = "normal"
    unbounded = True

    def __post_init__(self):
        _, sigma = _numbers(self, 2)
        if not sigma > 0:
            raise ValueError(f"{self.text}: needs sigma > 0")

    def draw(self, rng, n):
        from scipy import stats
        return _scipy(stats.norm(*self.args), rng, n)

    def probes(self):
        mu, _ = self.args
        return [(-_BIG, "unbounded below"), (_BIG, "unbounded above"), (mu, "its mean")]


@dataclass(frozen=True)
class TruncNormal(Law):
    name = "truncnormal"

    def __post_init__(self):
        mu, sigma, lo, hi = _numbers(self, 4, finite=False)
        if not (math.isfinite(mu) and math.isfinite(sigma) and sigma > 0):
            raise ValueError(f"{self.text}: needs finite mu and sigma > 0")
        if not lo < hi:
            raise ValueError(f"{self.text}: needs lo < hi")

    def draw(self, rng, n):
        from scipy import stats
        mu, sigma, lo, hi = self.args
        return _scipy(stats.truncnorm((lo - mu) / sigma, (hi - mu) / sigma, loc=mu,
                                            scale=sigma), rng, n)

    def probes(self):
        mu, _, lo, hi = self.args
        return [(lo if math.isfinite(lo) else -_BIG, "its lower bound"),
                (hi if math.isfinite(hi) else _BIG, "its upper bound"),
                (min(max(mu, lo), hi), "its mode")]

    @property
    def unbounded(self):
        return not (math.isfinite(self.args[2]) and math.isfinite(self.args[3]))


@dataclass(frozen=True)
class LogNormal(Law):
    name = "lognormal"
    unbounded = True

    def __post_init__(self):
        _, sigma = _numbers(self, 2)
        if not sigma > 0:
            raise ValueError(f"{self.text}: needs sigma > 0")

    def draw(self, rng, n):
        from scipy import stats
        mu, sigma = self.args
        return _scipy(stats.lognorm(s=sigma, scale=math.exp(mu)), rng, n)

    def probes(self):
        return [(5e-324, "near its lower bound 0"), (_BIG, "unbounded above"),
                (math.exp(self.args[0]), "its median")]


@dataclass(frozen=True)
class Choice(Law):
    name = "choice"

    def __post_init__(self):
        if not self.args:
            raise ValueError("choice(...) needs at least one value")
        kinds = {type(a) for a in self.args}
        if len(kinds - {int, float}) + (1 if kinds & {int, float} else 0) > 1:
            raise ValueError(f"{self.text}: values must be all numbers or all strings")
        if kinds == {int, float}:  # one column type, whichever values a sample draws
            object.__setattr__(self, "args", tuple(float(a) for a in self.args))

    def draw(self, rng, n):
        picks = rng.integers(0, len(self.args), size=n)
        return [self.args[i] for i in picks]

    def probes(self):
        return [(a, "one of its values") for a in self.args]


@dataclass(frozen=True)
class Grid(Law):
    name = "grid"
    grid = True

    def __post_init__(self):
        a, b, n = _numbers(self, 3)
        if not (float(n).is_integer() and 1 <= n <= MAX_DESIGN):
            raise ValueError(f"{self.text}: n must be a whole number between 1 and "
                             f"{MAX_DESIGN:,} (the points of a sweep)")
        if n > 1 and not a < b:
            raise ValueError(f"{self.text}: needs a < b")

    def points(self) -> list[float]:
        a, b, n = self.args
        return [float(x) for x in np.linspace(a, b, int(n))]

    def probes(self):
        points = self.points() if self.args[2] <= 5 else [
            float(self.args[0]), float(np.linspace(*self.args[:2], int(self.args[2]))[
                int(self.args[2]) // 2]), float(self.args[1])]
        return [(x, "one of its points") for x in points]


LAWS = {cls.name: cls for cls in (Uniform, LogUniform, Normal, TruncNormal, LogNormal, Choice,
                                  Grid)}
_LAW = re.compile(r"^\s*([A-Za-z_]+)\s*\((.*)\)\s*$", re.S)


def parse_law(text) -> Law:
    """``"uniform(1.2, 1.8)"`` → `Uniform`; ValueError with the laws listed otherwise."""
    usage = ("laws: uniform(a,b), log_uniform(a,b), normal(mu,sigma), "
             "truncnormal(mu,sigma,lo,hi), lognormal(mu,sigma), choice(v1,v2,...), grid(a,b,n)")
    if not isinstance(text, str):
        raise ValueError(f"a law must be written as a string such as \"uniform(1.2, 1.8)\", "
                         f"got {text!r}")
    m = _LAW.match(text)
    if not m:
        raise ValueError(f"{text!r} is not a law; {usage}")
    name, body = m.group(1).lower(), m.group(2)
    if name not in LAWS:
        close = difflib.get_close_matches(name, LAWS, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"unknown law {name!r}{hint}; {usage}")
    return LAWS[name](args=_arguments(body, text))


def _arguments(body: str, text: str) -> tuple:
    if not body.strip():
        return ()
    try:
        return tuple(tomllib.loads(f"v = [{body}]")["v"])
    except tomllib.TOMLDecodeError:
        parts = [p.strip() for p in body.split(",")]
        if not all(re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.\-]*", p) for p in parts):
            raise ValueError(f"{text!r}: arguments must be numbers or names") from None
        return tuple(parts)


def _numbers(law: Law, count: int, finite: bool = True) -> tuple:
    args = law.args
    if len(args) != count:
        raise ValueError(f"{law.text}: {law.name} takes {count} numbers, got {len(args)}")
    for a in args:
        if isinstance(a, bool) or not isinstance(a, (int, float)) or (finite and not
                                                                     math.isfinite(a)):
            raise ValueError(f"{law.text}: arguments must be finite numbers, got {a!r}")
    return args


def _fmt(x) -> str:
    return repr(x) if isinstance(x, str) else f"{x:g}" if isinstance(x, float) else str(x)


# -- the specification ------------------------------------------------------------------------

@dataclass(frozen=True)
class Parameter:
    target: runner.Target
    law: Law

    @property
    def path(self) -> str:
        return self.target.path


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: the parameters, the fixed settings, the count and the seed."""

    parameters: tuple[Parameter, ...]
    fixed: dict          # {Target: value}, applied to every sample
    samples: int         # random draws per grid point
    seed: int
    controllers: tuple[str, ...]

    @property
    def paths(self) -> list[str]:
        return [p.path for p in self.parameters]

    @property
    def size(self) -> int:
        """Number of samples in the design."""
        grid = math.prod(int(p.law.args[2]) for p in self.parameters if p.law.grid)
        return grid * (self.samples if any(not p.law.grid for p in self.parameters) else 1)

    def canonical(self) -> dict:
        """What makes two specifications the same sweep (stored beside the results)."""
        return {"samples": self.samples, "seed": self.seed, "controllers": list(self.controllers),
                "vary": {p.path: p.law.text for p in self.parameters},
                "set": {t.path: v for t, v in self.fixed.items()}}

    def design(self) -> list[tuple]:
        """One tuple of values per sample, in `paths` order (see the module docstring)."""
        draws = self.samples if any(not p.law.grid for p in self.parameters) else 1
        grids = [p for p in self.parameters if p.law.grid]
        points = list(itertools.product(*(p.law.points() for p in grids))) or [()]
        total = len(points) * draws
        columns = []
        for p in self.parameters:
            if p.law.grid:
                k = grids.index(p)
                columns.append([points[s // draws][k] for s in range(total)])
            else:
                rng = np.random.default_rng([self.seed, zlib.crc32(p.path.encode())])
                columns.append(p.law.draw(rng, total))
        return [tuple(col[s] for col in columns) for s in range(total)]


def resolve(scenario: Scenario, *, vary=(), samples=None, seed=None, controllers=None,
            table: dict | None = None) -> SweepSpec:
    """Merge the scenario's ``[sweep]`` (or ``table``) with command-line values; check it.

    ``vary``: ``"PATH=LAW"`` strings (``--vary``); the others override the table's keys."""
    src = scenario.source
    table = scenario.raw.get("sweep", {}) if table is None else table
    if not isinstance(table, dict):
        raise SpecError(f"{src}: sweep must be a table ([sweep]), got {table!r}")
    _unknown(table, {"samples", "seed", "controllers", "vary", "set"}, f"{src}: [sweep]")
    resolved = scenario.resolved(per_joint_lists=True)

    laws: dict[str, tuple[str, Any]] = {}  # path -> (where, law text)
    table_laws = _flatten(_table(table, "vary", src))
    if not vary:
        for path, text in table_laws.items():
            laws[path] = (f"{src}: [sweep.vary] {path}", text)
    for item in vary:
        path, sep, text = str(item).partition("=")
        if not sep or not path.strip() or not text.strip():
            raise SpecError(f"--vary needs PATH=LAW such as arm.masses[1]=uniform(1.2,1.8), "
                            f"got {item!r}")
        if path.strip() in laws:
            raise SpecError(f"--vary {path.strip()} is given twice ({laws[path.strip()][1]} and "
                            f"{text.strip()}); give each path once")
        laws[path.strip()] = (f"--vary {path.strip()}", text.strip())
    if not laws:
        raise SpecError(f"{src}: nothing varies: give --vary PATH=LAW (e.g. "
                        f"friction.coulomb=uniform(4,8)) or a [sweep.vary] table")

    fixed = {}
    for path, value in _flatten(_table(table, "set", src)).items():
        fixed[_target(path, resolved, f"{src}: [sweep.set] {path}")] = value
    base_raw = runner.apply(scenario.raw, fixed, resolved)
    try:
        from_dict(copy.deepcopy(base_raw), source=src)
    except ScenarioError as exc:
        raise SpecError(f"{src}: [sweep.set]: {_reason(exc)}") from None

    params = []
    seen = {}
    for path, (where, text) in laws.items():
        tgt = _target(path, resolved, where)
        if tgt.path in seen:
            raise SpecError(f"{where}: {tgt.path} is varied twice ({seen[tgt.path]} too)")
        seen[tgt.path] = where
        try:
            law = parse_law(text)
        except ValueError as exc:
            raise SpecError(f"{where}: {exc}") from None
        params.append((where, Parameter(tgt, law)))
    _overlaps([p for _, p in params], fixed, src)

    n = samples if samples is not None else table.get("samples", 100)
    n_where = "--samples" if samples is not None else f"{src}: sweep.samples"
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_DESIGN:
        raise SpecError(f"{n_where} must be a whole number between 1 and {MAX_DESIGN:,} (the "
                        f"samples of a sweep), got {n!r}")
    points = math.prod(int(p.law.args[2]) for _, p in params if p.law.grid)
    draws = n if any(not p.law.grid for _, p in params) else 1
    if points * draws > MAX_DESIGN:  # before any probe or draw
        where = "--vary" if points > MAX_DESIGN and vary else n_where if draws > 1 else src
        raise SpecError(f"{where}: the sweep would have {points * draws:,} samples ({points:,} "
                        f"grid points × {draws:,} draws); a sweep is limited to "
                        f"{MAX_DESIGN:,}: fewer samples or grid points")
    for where, p in params:
        _probe(where, p, base_raw, resolved, src)
    _probe_together([p for _, p in params], base_raw, resolved, src)
    s = seed if seed is not None else table.get("seed", 0)
    where = "--seed" if seed is not None else f"{src}: sweep.seed"
    if isinstance(s, bool) or not isinstance(s, int) or s < 0:
        raise SpecError(f"{where} must be a whole number >= 0, got {s!r}")
    labels = _labels(scenario, controllers, table, src)
    return SweepSpec(parameters=tuple(p for _, p in params), fixed=fixed, samples=n, seed=s,
                     controllers=labels)


def _labels(scenario, controllers, table, src) -> tuple[str, ...]:
    if controllers:
        where, labels = "--controller", list(controllers)
    else:
        where, labels = f"{src}: sweep.controllers", table.get("controllers",
                                                               list(scenario.controllers))
    if isinstance(labels, str) or not isinstance(labels, list) or not labels:
        raise SpecError(f"{where} must be a list of the scenario's controller labels, "
                        f"got {labels!r}")
    for label in labels:
        if label not in scenario.controllers:
            close = difflib.get_close_matches(str(label), list(scenario.controllers), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise SpecError(f"{where}: {label!r} is not a controller of the scenario{hint}; "
                            f"it has {', '.join(scenario.controllers)}")
    if len(set(labels)) != len(labels):
        raise SpecError(f"{where}: a controller is listed twice: {labels}")
    return tuple(labels)


def _target(path: str, resolved: dict, where: str) -> runner.Target:
    for prefix, why in FIXED.items():
        if path == prefix or path.startswith(prefix + ".") or path.startswith(prefix + "["):
            raise SpecError(f"{where}: {path} cannot vary within a sweep: {why}")
    if re.fullmatch(r"controllers\.[^.]+\.(type|preset)", path):
        raise SpecError(f"{where}: {path} cannot vary within a sweep: one batch runs one "
                        f"controller class; vary its gains instead")
    try:
        return runner.target(path, resolved)
    except ValueError as exc:
        raise SpecError(f"{where}: {exc}") from None


def _overlaps(params, fixed, src):
    for p in params:
        for t in fixed:
            if t.keys == p.target.keys and (t.index is None or p.target.index is None
                                            or t.index == p.target.index):
                raise SpecError(f"{src}: {p.path} is both varied and set in [sweep.set] "
                                f"({t.path})")
    for a, b in itertools.combinations(params, 2):
        if a.target.keys == b.target.keys and (a.target.index is None or b.target.index is None):
            raise SpecError(f"{src}: {a.path} and {b.path} set the same field; vary either the "
                            f"whole list or its elements")


def _probe(where, p: Parameter, raw, resolved, src):
    """Build the scenario at each value the law can produce; refuse it if one fails."""
    for value, what in p.law.probes():
        try:
            from_dict(runner.apply(raw, {p.target: value}, resolved), source=src)
        except ScenarioError as exc:
            shown = _fmt(value)
            if p.law.unbounded:
                hint = ("bound it, e.g. truncnormal(mu, sigma, lo, hi), or use a law with "
                        "bounded support inside the field's range")
            else:
                hint = "keep the law inside the field's range"
            raise SpecError(f"{where}: {p.law.text} can produce {p.path} = {shown} ({what}), "
                            f"which the scenario rejects: {_reason(exc)}; {hint}") from None


def _probe_together(params, raw, resolved, src):
    """All bounded laws at their lower bounds at once, then at their upper bounds."""
    for k, side in ((0, "lower"), (1, "upper")):
        values = {p.target: p.law.probes()[k][0] for p in params
                  if not p.law.unbounded and len(p.law.probes()) > k}
        if len(values) < 2:
            continue
        try:
            from_dict(runner.apply(raw, values, resolved), source=src)
        except ScenarioError as exc:
            raise SpecError(f"{src}: the varied fields at their {side} bounds together give a "
                            f"scenario the schema rejects: {_reason(exc)}") from None


def _reason(exc: Exception) -> str:
    """A schema message without its "file:line:" prefix."""
    return re.sub(r"^[^\s:]+(:\d+)?( \(--set [^)]*\))?: ", "", str(exc))


def _table(table: dict, key: str, src: str) -> dict:
    value = table.get(key, {})
    if not isinstance(value, dict):
        raise SpecError(f"{src}: sweep.{key} must be a table ([sweep.{key}]) of \"PATH\" = ..., "
                        f"got {value!r}")
    return value


def _flatten(table: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in table.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict):
            out.update(_flatten(value, path))
        else:
            out[path] = value
    return out


def _unknown(table: dict, allowed: set, where: str):
    for key in table:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise SpecError(f"{where}: unknown key {key!r}{hint}; allowed: "
                            f"{', '.join(sorted(allowed))}")
