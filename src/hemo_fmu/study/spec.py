"""Read and validate a study file (TOML): the base, the parameters to vary and the design.

The format is documented in README.md of this package ("Study files").  As for
scenarios, every problem is a ``StudyError`` naming the file, the field and
the fix, raised before a cluster starts or anything is written, and unknown
keys are errors.

A study file names

* ``[study]``: ``base`` (a TOML scenario, an openBF YAML model or an SSP system .ssd), the
  ``design`` (grid | list | random | lhs | sobol), ``samples`` and ``seed``;
* ``[run]``: optional overrides of the base's run controls (max_cycles,
  tolerance, cfl, output_dt, initial) and a uniform ``cell_size`` re-meshing;
* ``[groups]``: named lists of vessel names (or glob patterns);
* ``[[parameters]]``: what to vary and how (values, grid or distribution);
* ``[[pwv]]``: optional probe pairs whose pulse-wave velocity is reported.
"""
from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..cost import MAX_SAMPLES
from ..errors import ScenarioError
from ..reader import Reader, read_toml, table_array
from ..steady import INITIAL_STATES

DESIGNS = ("grid", "list", "random", "lhs", "sobol")
#: Scale factors of vessel properties ("beta" and "E" are one thing: beta is linear in E).
VESSEL_TYPES = ("stiffness", "beta", "E", "radius", "length", "Gamma")
#: Stenosis severity: the throat area ratio A_s / A0 of [[stenoses]] entries.
STENOSIS_TYPES = ("stenosis",)
#: Outlet parameters: Windkessel R1, R2, C and total resistance, reflection coefficient Rt.
PORT_TYPES = ("R1", "R2", "R_total", "C", "Rt")
INFLOW_TYPES = ("inflow",)
#: Heart parameters ("heart.<name>") belong to SSP system bases (co-simulation).
HEART_PREFIX = "heart."
#: FMU parameters of SSP bases: "<component>.<parameter>" (component: a name or glob pattern).
_FMU_PARAM = re.compile(r"^[A-Za-z0-9_*?\[\]!-]+\.[A-Za-z_][A-Za-z0-9_.\[\]]*$")
RADIUS_KEEP = ("E_h", "beta", "E_h_over_r")
DISTRIBUTIONS = ("uniform", "normal", "lognormal", "loguniform")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")

_TOP_KEYS = {"study", "run", "groups", "parameters", "pwv"}
#: Columns of samples.csv that are not parameters or features (execute.table_columns): a
#: parameter of one of these names would overwrite them.  (Feature columns hold a '.', which
#: no parameter name does.)
RESULT_COLUMNS = ("id", "block", "converged", "cycles", "cycle_difference_mmHg", "wall_time_s",
                  "cpu_time_s", "status", "message")
_STUDY_KEYS = {"name", "base", "runner", "design", "samples", "seed", "description"}
_RUN_KEYS = {"max_cycles", "tolerance", "cfl", "output_dt", "cell_size", "initial"}
_PARAM_KEYS = {"name", "type", "vessels", "group", "ports", "stenoses", "mode", "keep", "values",
               "grid", "distribution", "description"}
_DIST_KEYS = {"kind", "low", "high", "mean", "std", "median", "sigma"}


class StudyError(ScenarioError):
    """A study file that cannot be run as written (same form as a scenario error)."""


class ParameterError(ValueError):
    """Parameter values that cannot be applied to the base (recorded as status 'invalid')."""


@dataclass
class Distribution:
    """A one-dimensional distribution, sampled through its inverse CDF (``ppf``).

    * uniform(low, high)
    * normal(mean, std)
    * lognormal(median, sigma): ln X ~ N(ln median, sigma^2)
    * loguniform(low, high): ln X ~ U(ln low, ln high)
    """
    kind: str
    low: float = math.nan
    high: float = math.nan
    mean: float = math.nan
    std: float = math.nan
    median: float = math.nan
    sigma: float = math.nan

    def ppf(self, u):
        from scipy import stats
        u = np.asarray(u, dtype=float)
        if self.kind == "uniform":
            return self.low + (self.high - self.low) * u
        if self.kind == "loguniform":
            return np.exp(np.log(self.low) + (np.log(self.high) - np.log(self.low)) * u)
        if self.kind == "normal":
            return stats.norm.ppf(u, loc=self.mean, scale=self.std)
        return stats.lognorm.ppf(u, s=self.sigma, scale=self.median)

    def as_dict(self):
        return {k: v for k, v in self.__dict__.items() if not (isinstance(v, float) and math.isnan(v))}


@dataclass
class Parameter:
    """One varied quantity; its value in a sample is a scale factor (mode "scale") or SI value."""
    name: str
    type: str  # canonical: stiffness | radius | length | R1 | R2 | R_total | C | Rt | inflow | <component>.<param>
    field: str  # "parameters[k]" for messages
    vessels: list | None = None  # names or glob patterns (vessel types)
    group: str | None = None
    ports: list | None = None  # names or glob patterns (port and inflow types)
    stenoses: list | None = None  # names or glob patterns (stenosis type)
    mode: str = "scale"  # scale | value
    keep: str = "E_h"  # radius: what the wall keeps (see apply.py)
    values: list | None = None
    distribution: Distribution | None = None
    description: str = ""

    def as_dict(self):
        d = {"name": self.name, "type": self.type, "mode": self.mode}
        for key in ("vessels", "group", "ports", "stenoses"):
            if getattr(self, key) is not None:
                d[key] = getattr(self, key)
        if self.type == "radius":
            d["keep"] = self.keep
        if self.values is not None:
            d["values"] = self.values
        if self.distribution is not None:
            d["distribution"] = self.distribution.as_dict()
        return d


@dataclass
class PWVPair:
    """Pulse-wave velocity between two probes: path length / foot-to-foot delay."""
    name: str
    start: str
    end: str
    distance: float | None = None  # m; None = path length along the vessels of each sample


@dataclass
class Study:
    name: str
    source: Path
    base: Path
    runner: str  # scenario | ssp
    design: str
    parameters: list
    samples: int | None = None
    seed: int | None = None
    groups: dict = field(default_factory=dict)
    run: dict = field(default_factory=dict)
    pwv: list = field(default_factory=list)
    description: str = ""

    @property
    def parameter_names(self):
        return [p.name for p in self.parameters]

    def canonical(self) -> dict:
        """Everything that decides the samples and their results, as plain JSON data."""
        return {"design": self.design, "samples": self.samples, "seed": self.seed,
                "runner": self.runner, "groups": self.groups, "run": self.run,
                "parameters": [p.as_dict() for p in self.parameters],
                "pwv": [[q.name, q.start, q.end, q.distance] for q in self.pwv]}

    def fingerprint(self, extra=b"") -> str:
        """SHA-256 of the canonical study, the bytes of the base file and ``extra``
        (the runner's data read from other files, e.g. inflow tables).

        A results directory belongs to one fingerprint: a restart with a changed
        study or base scenario is refused instead of mixing results.
        """
        h = hashlib.sha256(json.dumps(self.canonical(), sort_keys=True).encode())
        if self.base.is_file():
            h.update(self.base.read_bytes())
        h.update(extra)
        return h.hexdigest()


class _Reader(Reader):
    """The typed reader (hemo_fmu.reader), raising StudyError, plus lists and integers."""

    def __init__(self, source, table, path, allowed):
        super().__init__(source, table, path, allowed, error=StudyError)

    def integer(self, key, default=None, minimum=None):
        if key not in self.table:
            return default
        v = self.table[key]
        if isinstance(v, bool) or not isinstance(v, int) or (minimum is not None and v < minimum):
            self.fail(key, f"{v!r} is not an integer >= {minimum}", f"give {key} as an integer >= {minimum}")
        return v

    def strings(self, key):
        if key not in self.table:
            return None
        v = self.table[key]
        if isinstance(v, str):
            v = [v]
        if not isinstance(v, list) or not v or not all(isinstance(s, str) for s in v):
            self.fail(key, f"{v!r} is not a list of names", f'write {key} = ["name", ...] (glob patterns allowed)')
        return list(v)

    def numbers(self, key):
        v = self.table[key]
        if (not isinstance(v, list) or not v or
                not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)):
            self.fail(key, f"{v!r} is not a list of numbers", f"write {key} = [0.8, 1.0, 1.2]")
        return [float(x) for x in v]


def _read_distribution(source, spec, path):
    r = _Reader(source, spec, path, _DIST_KEYS)
    kind = r.string("kind", choices=DISTRIBUTIONS)
    needs = {"uniform": ("low", "high"), "loguniform": ("low", "high"),
             "normal": ("mean", "std"), "lognormal": ("median", "sigma")}[kind]
    extra = set(spec) - {"kind", *needs}
    if extra:
        r.fail(sorted(extra)[0], f"not a parameter of a {kind} distribution", f"give {' and '.join(needs)}")
    d = Distribution(kind, **{k: r.number(k) for k in needs})
    if kind in ("uniform", "loguniform") and not d.low < d.high:
        r.fail("high", f"high = {d.high} is not above low = {d.low}", "give low < high")
    if kind == "loguniform" and d.low <= 0:
        r.fail("low", f"{d.low} must be > 0 for a log-uniform distribution", "give 0 < low < high")
    if kind == "normal" and d.std <= 0:
        r.fail("std", f"{d.std} must be > 0", "give a positive standard deviation")
    if kind == "lognormal" and (d.median <= 0 or d.sigma <= 0):
        r.fail("sigma" if d.median > 0 else "median", "median and sigma must be > 0",
               "give the median of X (> 0) and sigma of ln X (> 0)")
    return d


def _read_grid(source, spec, path):
    r = _Reader(source, spec, path, {"low", "high", "n", "log"})
    low, high = r.number("low"), r.number("high")
    n = r.integer("n", minimum=1)
    if n is None:
        r.fail("n", "missing", "give the number of grid points n")
    if n > MAX_SAMPLES:  # before the grid is built in memory
        r.fail("n", f"{n} grid points are more than a study can run (at most {MAX_SAMPLES:.0e} samples)",
               "give fewer grid points")
    log = spec.get("log", False)
    if not isinstance(log, bool):
        r.fail("log", f"{log!r} is not true/false", "write log = true for geometric spacing")
    if log and (low <= 0 or high <= 0):
        r.fail("low", "a logarithmic grid needs positive bounds", "give low, high > 0")
    pts = np.geomspace(low, high, n) if log else np.linspace(low, high, n)
    return [float(x) for x in pts]


def _canonical_type(t):
    if t in ("stiffness", "beta", "E"):
        return "stiffness"
    return t


def _read_parameter(source, table, k, design):
    path = f"parameters[{k}]"
    r = _Reader(source, table, path, _PARAM_KEYS)
    known = VESSEL_TYPES + PORT_TYPES + INFLOW_TYPES + STENOSIS_TYPES
    ptype = r.string("type")
    if ptype not in known and not _FMU_PARAM.match(ptype):
        r.fail("type", f"{ptype!r} is not known",
               f"use one of: {', '.join(known)}, or heart.<name> / <component>.<parameter> (SSP bases)")
    name = r.string("name")
    if not _NAME.match(name):
        r.fail("name", f"{name!r} is not a plain identifier", "use letters, digits and _ (it becomes a CSV column)")
    if name in RESULT_COLUMNS:
        r.fail("name", f"{name!r} is a column of samples.csv already (the sample's own)",
               f"rename the parameter (e.g. {name}_value); taken: {', '.join(RESULT_COLUMNS)}")
    p = Parameter(name=name, type=_canonical_type(ptype), field=path,
                  description=r.string("description", default=""))
    if p.type in ("Gamma", "stenosis"):
        # Gamma [Pa s m] and the area ratio A_s / A0 are set as values (default) or scaled
        p.mode = r.string("mode", default="value", choices=("scale", "value"))
        other = ("ports", "stenoses") if p.type == "Gamma" else ("ports", "vessels", "group")
        for key in other:
            if r.has(key):
                r.fail(key, f"a {ptype} parameter applies to "
                       + ("vessels" if p.type == "Gamma" else "stenoses"),
                       "give vessels or group instead" if p.type == "Gamma"
                       else 'give stenoses = ["name", ...] instead')
        if p.type == "stenosis":
            p.stenoses = r.strings("stenoses") or ["*"]
        else:
            p.vessels = r.strings("vessels")
            p.group = r.string("group", default="") or None
            if p.vessels is None and p.group is None:
                p.vessels = ["*"]
    elif p.type in VESSEL_TYPES:
        if r.has("ports"):
            r.fail("ports", f"a {ptype} parameter applies to vessels", "give vessels or group instead")
        if r.has("vessels") and r.has("group"):
            r.fail("group", "vessels and group both given", "give a list of vessels or one group name")
        p.vessels = r.strings("vessels")
        p.group = r.string("group", default="") or None
        if p.vessels is None and p.group is None:
            p.vessels = ["*"]
        if r.has("mode") and r.table["mode"] != "scale":
            r.fail("mode", "vessel properties are varied by scale factors", 'remove mode (or write mode = "scale")')
    else:
        if r.has("vessels") or r.has("group"):
            key = "vessels" if r.has("vessels") else "group"
            r.fail(key, f"a {ptype} parameter applies to ports", 'give ports = ["name", ...] instead')
        p.ports = r.strings("ports")
        p.mode = r.string("mode", default="scale", choices=("scale", "value"))
        if p.type == "inflow" and p.mode == "value":
            r.fail("mode", "the inflow is varied by a scale factor of its waveform", 'remove mode')
    if r.has("keep"):
        if p.type != "radius":
            r.fail("keep", "keep applies to radius parameters only", "remove it")
        p.keep = r.string("keep", choices=RADIUS_KEEP)
    given = [key for key in ("values", "grid", "distribution") if r.has(key)]
    if len(given) != 1:
        r.fail("values", "give exactly one of values, grid or distribution" if given else "missing",
               'write values = [0.9, 1.1], grid = { low = 0.9, high = 1.1, n = 3 } or '
               'distribution = { kind = "uniform", low = 0.9, high = 1.1 }')
    if given[0] == "values":
        p.values = r.numbers("values")
    elif given[0] == "grid":
        p.values = _read_grid(source, r.table["grid"], f"{path}.grid")
    else:
        p.distribution = _read_distribution(source, r.table["distribution"], f"{path}.distribution")
    if design in ("grid", "list") and p.values is None:
        r.fail("distribution", f"a {design} design takes values or a grid",
               'give values = [...] or grid = {...}, or set design = "random" | "lhs" | "sobol"')
    if design in ("random", "lhs", "sobol") and p.distribution is None:
        r.fail(given[0], f"a {design} design samples distributions",
               'give distribution = { kind = "uniform", low = ..., high = ... }, or set design = "grid"')
    return p


def design_size(design, samples, params) -> int:
    """How many samples the design has (grid: the product of the value counts; Saltelli:
    N (d + 2)), computed without building it."""
    if design == "grid":
        return math.prod(len(p.values) for p in params)
    if design == "list":
        return len(params[0].values)
    return samples * (len(params) + 2) if design == "sobol" else samples


def _check_design_size(source, design, samples, params):
    n = design_size(design, samples, params)
    if n > MAX_SAMPLES:
        what = {"grid": "the grid's value counts multiply to", "sobol": "Saltelli's scheme runs N (d + 2) ="}
        raise StudyError(source, "parameters" if design == "grid" else "study.samples",
                         f"{what.get(design, 'the design has')} {n:.3g} samples, more than a study "
                         f"can run (at most {MAX_SAMPLES:.0e})",
                         "give fewer values or grid points" if design == "grid" else "give fewer samples")


def load_study(path) -> Study:
    """Read a study file into a validated ``Study`` (the base is checked by its runner): a
    path, or the name of a bundled study (``"study_cca"``), as ``hemo-fmu study`` takes it."""
    from ..paths import resolve_input
    path = resolve_input(path, (".toml",))
    return study_from_dict(read_toml(path, "study", StudyError), str(path), path.parent)


def study_base(base_name, base_dir) -> Path:
    """The base file of a study: ``base`` relative to the study's folder; when no such file
    is there and it names a bundled system (``heart_aortic_bifurcation``, with or without
    ``.ssd``), that system's .ssd in the user cache (its FMUs built there once, one line
    says so: hemo_fmu.systems.cache), so that a bundled study, or a copy of one, runs
    anywhere."""
    base = (Path(base_dir) / base_name).resolve()
    if base.exists() or "/" in base_name or "\\" in base_name:
        return base
    from ..systems.bundled import BUNDLED_SYSTEMS
    stem = base_name[:-len(".ssd")] if base_name.lower().endswith(".ssd") else base_name
    if stem not in BUNDLED_SYSTEMS:
        return base
    from ..systems.cache import cached_system
    return cached_system(stem)


def study_from_dict(data, source="<study>", base_dir=".") -> Study:
    top = _Reader(source, data, "", _TOP_KEYS)
    for key in ("parameters", "pwv"):
        table_array(top, data, key)
    head = _Reader(source, data.get("study", {}), "study", _STUDY_KEYS)
    base_name = head.string("base")
    base = study_base(base_name, base_dir)
    runner = head.string("runner", default="ssp" if base.suffix.lower() in (".ssp", ".ssd") else "scenario",
                         choices=("scenario", "ssp"))
    design = head.string("design", choices=DESIGNS)
    samples = head.integer("samples", minimum=1)
    if samples is not None and samples > MAX_SAMPLES:  # before the design is built in memory
        head.fail("samples", f"{samples} samples are more than a study can run (at most "
                  f"{MAX_SAMPLES:.0e})", "give fewer samples (a study is resumable: run it in parts "
                  "with --max-samples, not one design of this size)")
    seed = head.integer("seed", minimum=0)
    if design in ("random", "lhs", "sobol"):
        if samples is None:
            head.fail("samples", "missing", f"give the number of samples of the {design} design" +
                      (" (base size N, a power of 2; the study runs N (d + 2) samples)" if design == "sobol" else ""))
        if seed is None:
            head.fail("seed", "missing", "give a seed (an integer >= 0) so that the design is reproducible")
        if design == "sobol" and samples & (samples - 1):
            head.fail("samples", f"{samples} is not a power of 2",
                      f"give a power of 2 (e.g. {1 << max(1, samples.bit_length() - 1)}): Sobol' points balance only then")
    elif head.has("samples"):
        head.fail("samples", f"a {design} design has as many samples as its values give", "remove samples")

    run_r = _Reader(source, data.get("run", {}), "run", _RUN_KEYS)
    run = {}
    for key in ("tolerance", "cfl", "output_dt", "cell_size"):
        if run_r.has(key):
            run[key] = run_r.number(key, positive=True)
    if run_r.has("max_cycles"):
        run["max_cycles"] = run_r.integer("max_cycles", minimum=1)
    if run_r.has("initial"):
        run["initial"] = run_r.string("initial", choices=INITIAL_STATES)

    groups_table = data.get("groups", {})
    g = _Reader(source, groups_table, "groups", set(groups_table) if isinstance(groups_table, dict) else set())
    groups = {gname: g.strings(gname) for gname in groups_table}

    tables = data.get("parameters", [])
    if not isinstance(tables, list) or not tables:
        raise StudyError(source, "parameters", "no parameters", "add at least one [[parameters]] table")
    params = [_read_parameter(source, t, k, design) for k, t in enumerate(tables)]
    seen = set()
    for k, p in enumerate(params):
        if p.name in seen:
            raise StudyError(source, f"parameters[{k}].name", f"{p.name!r} is used twice", "give each parameter a unique name")
        seen.add(p.name)
        if p.group is not None and p.group not in groups:
            raise StudyError(source, f"parameters[{k}].group", f"unknown group {p.group!r}",
                             f"define it under [groups] ({', '.join(groups) or 'none defined'})")
    _check_design_size(source, design, samples, params)
    if design == "list":
        lengths = {len(p.values) for p in params}
        if len(lengths) > 1:
            raise StudyError(source, "parameters", f"value lists of different lengths {sorted(lengths)}",
                             "a list design pairs the k-th values of all parameters: give lists of one length")

    pwv = []
    for k, t in enumerate(data.get("pwv", [])):
        r = _Reader(source, t, f"pwv[{k}]", {"name", "from", "to", "distance"})
        name = r.string("name")
        if not _NAME.match(name):
            r.fail("name", f"{name!r} is not a plain identifier", "use letters, digits and _")
        pwv.append(PWVPair(name, r.string("from"), r.string("to"),
                           r.number("distance", positive=True) if r.has("distance") else None))
    return Study(name=head.string("name", default=Path(source).stem), source=Path(source), base=base,
                 runner=runner, design=design, parameters=params, samples=samples, seed=seed,
                 groups=groups, run=run, pwv=pwv, description=head.string("description", default=""))
