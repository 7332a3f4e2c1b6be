"""The study file: a base design, the parameters to vary and how, what to record, what to optimise.

A study file is TOML, validated as strictly as a design file: an unknown or misspelt key is
refused with the nearest valid one, and every parameter must name a design key
(``tooth.rho_a``). Each sampled design is built the way a design file is loaded
(:meth:`hdgear.design.Design.from_dict` on the base design's tables with the sample's values
set), so it passes the same validation; a sample that validation refuses is kept, as a
*refused* sample with the :class:`~hdgear.errors.DesignError` message as its reason.

::

    [study]
    name = "fig6"                 # default: the file's stem
    base = "my-drive.toml"        # a design file, relative to this file (default: the built-in design)
    sampling = "grid"             # grid | random | sobol | lhs
    samples = 64                  # designs drawn by random, sobol and lhs
    seed = 0

    [base.tooth]                  # design tables set over the base, as in a design file
    delta_deg = 6.0

    [parameters]
    "tooth.rho_a" = { range = [0.50, 0.70], steps = 5 }
    "tooth.rho_f" = { values = [0.54, 0.59, 0.64] }

    [[designs]]                   # explicit designs, evaluated after the sampled ones
    "gear.z_flex" = 100
    "gear.z_circ" = 102

    [evaluate]
    metrics = ["profile_gap_23_mm", "engaged_teeth"]
    angles = 8                    # check.angles for every design
    check_3d = false
    solids = false

    [optimize]
    trials = 40
    objectives = [{ metric = "lost_motion_arcmin", goal = "minimize" }]
    constraints = [{ metric = "engaged_min", min = 90 }]

    [figures]
    axes = ["tooth.rho_a", "tooth.rho_f"]
    maps = ["profile_gap_23_mm"]
"""

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from .. import __version__
from ..design import MAX_DESIGN_BYTES, Design, _check_name, _coerce, load_design, schema
from ..errors import DesignError

__all__ = ["METRICS", "TIME_COLUMNS", "STATUSES", "Parameter", "Objective", "Constraint", "Sample", "Study",
           "load_study", "study_from_dict", "design_key", "study_template", "MAX_DESIGNS"]

#: metric → (type, unit, meaning, what it needs: "solve", "check" or "solids")
METRICS: dict[str, tuple[str, str, str, str]] = {
    "engaged_teeth": ("int", "", "teeth in mesh at θ = 0", "check"),
    "engaged_min": ("int", "", "fewest teeth in mesh over the mesh period", "check"),
    "min_clearance_mm": ("float", "mm", "smallest signed clearance of any tooth (negative: penetration)", "check"),
    "max_penetration_mm": ("float", "mm", "deepest overlap of the two outlines (0 when none)", "check"),
    "interference": ("bool", "", "a tooth interferes (overlap deeper than check.interference_tol)", "check"),
    "lost_motion_arcmin": ("float", "arcmin", "largest lost motion at the output over the mesh period", "check"),
    "profile_gap_23_mm": ("float", "mm", "gap between conjugate profiles 2 and 3 (the paper's Fig. 6)", "solve"),
    "cs_max_curvature_per_mm": ("float", "1/mm", "largest |curvature| along the circular spline's flank, "
                                "the tooth corners' paths included", "solve"),
    "cs_conjugate_max_curvature_per_mm": ("float", "1/mm", "largest |curvature| of the circular spline's "
                                          "conjugate (envelope) flank", "solve"),
    "flexspline_volume_mm3": ("float", "mm³", "flexspline solid volume", "solids"),
    "circular_spline_volume_mm3": ("float", "mm³", "circular spline solid volume", "solids"),
    "wave_generator_volume_mm3": ("float", "mm³", "wave generator solid volume", "solids"),
}
#: times recorded for every design (s): solve, check, solids, the whole evaluation on its worker (wall
#: clock) and the CPU time its worker process spent meanwhile
TIME_COLUMNS = ("solve_s", "check_s", "solids_s", "time_s", "cpu_s")
#: a row's status → its exit code (None: the evaluation never finished)
STATUSES: dict[str, int | None] = {
    "ok": 0, "interference": 1, "refused": 2, "solver failed": 3, "kernel failed": 4,
    "failed": None, "error": 6,
}
SAMPLINGS = ("grid", "random", "sobol", "lhs")
#: no study may hold more designs than this (every run stays bounded)
MAX_DESIGNS = 1_000_000
_SPEC_KEYS = {"values", "range", "steps", "step", "log"}
_TOP = {"study", "base", "parameters", "designs", "evaluate", "optimize", "figures"}
_STUDY_KEYS = {"name", "base", "sampling", "samples", "seed"}
_EVAL_KEYS = {"metrics", "angles", "check_3d", "solids"}
_OPT_KEYS = {"trials", "objectives", "constraints", "sampler", "seed", "best", "allow_interference"}
_FIG_KEYS = {"axes", "maps"}
SAMPLERS = ("auto", "tpe", "nsga2", "random")


def _unknown(where: str, key: str, allowed) -> DesignError:
    near = difflib.get_close_matches(key, sorted(allowed), n=1, cutoff=0.6)
    hint = f"; did you mean '{near[0]}'?" if near else f"; valid keys here: {', '.join(sorted(allowed))}"
    return DesignError(f"{where}{key}" if where else key, None, f"unknown key{hint}")


def _check_keys(table: dict, allowed: set[str], where: str) -> None:
    for k in table:
        if k not in allowed:
            err = _unknown(where, k, allowed)
            raise DesignError(err.parameter, table[k], err.reason)


def _design_fields() -> dict[str, Any]:
    """'section.key' → dataclass field, for every key of a design file."""
    return {f"{section}.{f.name}": f for section, _, flds in schema() for f in flds}


def _field_kind(fld) -> str:
    t = str(fld.type)
    return "float" if "float" in t else "int" if "int" in t else "str"


def _clean_float(v: float) -> float:
    """12 significant digits: grid values without binary noise (0.6, not 0.6000000000000001)."""
    return float(f"{v:.12g}")


# ------------------------------------------------------------------ parameters
@dataclass(frozen=True)
class Parameter:
    """One design key the study varies.

    ``values`` is a list (grid: every one; random methods: drawn uniformly); ``low``/``high``
    a range (grid: ``steps`` evenly spaced values or every ``step``; random methods and the
    optimiser: the whole range, log-uniform with ``log``).
    """

    key: str
    kind: str                          # float | int | str
    values: tuple | None = None
    low: float | None = None
    high: float | None = None
    steps: int | None = None
    step: float | None = None
    log: bool = False

    def grid(self) -> list:
        if self.values is not None:
            return list(self.values)
        if self.steps is None and self.step is None:
            raise DesignError(f"parameters.{self.key}", [self.low, self.high],
                              "a range needs steps = N or step = D for sampling = 'grid' "
                              "(or use a random sampling: random, sobol, lhs)")
        lo, hi = self.low, self.high
        if self.step is not None:
            n = int(math.floor((math.log(hi / lo) / math.log(self.step) if self.log else (hi - lo) / self.step)
                               + 1e-9)) + 1
            if self.log:
                vals = [lo * self.step ** i for i in range(n)]
            else:
                vals = [lo + i * self.step for i in range(n)]
        elif self.steps == 1:
            vals = [lo]
        elif self.log:
            vals = [lo * (hi / lo) ** (i / (self.steps - 1)) for i in range(self.steps)]
        else:
            vals = [lo + (hi - lo) * i / (self.steps - 1) for i in range(self.steps)]
        if self.kind == "int":
            return sorted({int(round(v)) for v in vals})
        return [_clean_float(v) for v in vals]

    def grid_size(self) -> int:
        if self.values is not None:
            return len(self.values)
        if self.steps is not None:
            return self.steps if self.kind != "int" else len(self.grid())
        if self.step is not None:
            span = (math.log(self.high / self.low) / math.log(self.step)) if self.log else \
                (self.high - self.low) / self.step
            return int(math.floor(span + 1e-9)) + 1
        return 0

    def at(self, u: float):
        """The value at ``u`` ∈ [0, 1): uniform (or log-uniform) over the range, or one of the values."""
        if self.values is not None:
            return self.values[min(int(u * len(self.values)), len(self.values) - 1)]
        lo, hi = self.low, self.high
        if self.kind == "int":
            if self.log:
                return int(min(hi, max(lo, math.floor(math.exp(math.log(lo) + u * (math.log(hi + 1) - math.log(lo)))))))
            return int(min(hi, lo + math.floor(u * (hi - lo + 1))))
        if self.log:
            return _clean_float(math.exp(math.log(lo) + u * (math.log(hi) - math.log(lo))))
        return _clean_float(lo + u * (hi - lo))


def _parameter(key: str, spec, fld) -> Parameter:
    where = f"parameters.{key}"
    kind = _field_kind(fld)
    if not isinstance(spec, dict):                       # a bare list or one fixed value
        spec = {"values": spec if isinstance(spec, list) else [spec]}
    _check_keys(spec, _SPEC_KEYS, where + ".")
    log = spec.get("log", False)
    if not isinstance(log, bool):
        raise DesignError(where + ".log", log, "must be true or false")
    if ("values" in spec) == ("range" in spec):
        raise DesignError(where, spec, "give either values = [...] or range = [low, high]")
    if "values" in spec:
        vals = spec["values"]
        if not isinstance(vals, list) or not vals:
            raise DesignError(where + ".values", vals, "must be a non-empty list")
        if len(vals) > MAX_DESIGNS:
            raise DesignError(where + ".values", len(vals), f"at most {MAX_DESIGNS} values")
        for extra in ("steps", "step", "log"):
            if extra in spec:
                raise DesignError(f"{where}.{extra}", spec[extra], "applies to a range, not to values")
        coerced = tuple(_coerce(where + ".values", fld, v) for v in vals)
        return Parameter(key, kind, values=coerced)
    if kind == "str":
        raise DesignError(where + ".range", spec["range"], "a text key takes values = [...], not a range")
    rng = spec["range"]
    if not (isinstance(rng, list) and len(rng) == 2):
        raise DesignError(where + ".range", rng, "must be [low, high]")
    lo, hi = (_coerce(where + ".range", fld, v) for v in rng)
    if not lo < hi:
        raise DesignError(where + ".range", rng, "low must be below high")
    if log and lo <= 0:
        raise DesignError(where + ".log", log, "a log range needs low > 0")
    steps = spec.get("steps")
    step = spec.get("step")
    if steps is not None and step is not None:
        raise DesignError(where, spec, "give steps or step, not both")
    if steps is not None:
        if isinstance(steps, bool) or not isinstance(steps, int) or not 1 <= steps <= MAX_DESIGNS:
            raise DesignError(where + ".steps", steps, f"must be a whole number in [1, {MAX_DESIGNS}]")
    if step is not None:
        if isinstance(step, bool) or not isinstance(step, (int, float)) or not math.isfinite(step) or step <= 0 \
                or (log and step <= 1):
            raise DesignError(where + ".step", step, "must be a positive number (a factor > 1 with log = true)")
        span = (math.log(hi / lo) / math.log(step)) if log else (hi - lo) / step
        if span + 1 > MAX_DESIGNS:
            raise DesignError(where + ".step", step, f"gives over {MAX_DESIGNS} values")
        if kind == "int" and not log and float(step) != int(step):
            raise DesignError(where + ".step", step, "must be a whole number for a whole-number key")
    return Parameter(key, kind, low=lo, high=hi, steps=steps, step=step, log=log)


def _flatten(table: dict, prefix: str = "", leaf=None) -> dict[str, Any]:
    """Nested TOML tables to dotted keys: {"tooth": {"rho_a": x}} and {"tooth.rho_a": x} alike.
    ``leaf(value)`` says where to stop (a parameter's spec table)."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and not (leaf and leaf(v)):
            out.update(_flatten(v, key + ".", leaf))
        else:
            out[key] = v
    return out


def _design_key(key: str, value, fields_by_key: dict, where: str):
    if key not in fields_by_key:
        near = difflib.get_close_matches(key, sorted(fields_by_key), n=1, cutoff=0.6)
        hint = f"; did you mean '{near[0]}'?" if near else "; give a design key as section.key, e.g. tooth.rho_a"
        raise DesignError(f"{where}{key}", value, f"not a design key{hint}")
    return fields_by_key[key]


# ------------------------------------------------------------------ objectives
@dataclass(frozen=True)
class Objective:
    metric: str
    goal: str                           # minimize | maximize

    @property
    def sign(self) -> float:
        return 1.0 if self.goal == "minimize" else -1.0


@dataclass(frozen=True)
class Constraint:
    metric: str
    min: float | None = None
    max: float | None = None

    def violation(self, value) -> float:
        """≤ 0 when satisfied (optuna's convention); +inf when the metric is missing."""
        if value is None or (isinstance(value, float) and not math.isfinite(value)):
            return math.inf
        v = float(value)
        c = -math.inf
        if self.max is not None:
            c = max(c, v - self.max)
        if self.min is not None:
            c = max(c, self.min - v)
        return c

    def text(self) -> str:
        parts = []
        if self.min is not None:
            parts.append(f"{self.metric} ≥ {self.min:g}")
        if self.max is not None:
            parts.append(f"{self.metric} ≤ {self.max:g}")
        return " and ".join(parts)


# ------------------------------------------------------------------ samples
@dataclass
class Sample:
    """One design of the study: its inputs, and the design (None when validation refused it)."""

    index: int
    inputs: dict[str, Any]
    design: Design | None
    key: str
    reason: str | None = None          # the DesignError message of a refused sample

    @property
    def refused(self) -> bool:
        return self.design is None


def design_key(design: Design) -> str:
    """The identity of a design's result: a hash of its resolved TOML and the hdgear version."""
    text = f"hdgear {__version__}\n" + design.to_toml(resolved=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:20]


def _refused_key(base: Design, inputs: dict) -> str:
    text = json.dumps({"hdgear": __version__, "base": base.to_toml(resolved=True), "inputs": inputs},
                      sort_keys=True, default=str)
    return "r" + hashlib.sha256(text.encode("utf-8")).hexdigest()[:19]


# ------------------------------------------------------------------ the study
@dataclass
class Study:
    name: str
    path: Path | None
    base: Design
    base_source: str
    parameters: list[Parameter]
    sampling: str = "grid"
    samples_n: int | None = None
    seed: int = 0
    explicit: list[dict[str, Any]] = field(default_factory=list)
    metrics: list[str] = field(default_factory=lambda: list(_DEFAULT_METRICS))
    angles: int | None = None
    check_3d: bool = False
    solids: bool = False
    trials: int = 32
    objectives: list[Objective] = field(default_factory=list)
    constraints: list[Constraint] = field(default_factory=list)
    sampler: str = "auto"
    opt_seed: int = 0
    best: int = 5
    allow_interference: bool = False
    axes: list[str] | None = None
    maps: list[str] | None = None

    # -------------------------------------------------------------- columns
    @property
    def input_columns(self) -> list[str]:
        cols = [p.key for p in self.parameters]
        for d in self.explicit:
            cols += [k for k in d if k not in cols]
        return cols

    def input_kinds(self) -> dict[str, str]:
        f = _design_fields()
        return {k: _field_kind(f[k]) for k in self.input_columns}

    @property
    def needs_check(self) -> bool:
        return any(METRICS[m][3] == "check" for m in self.metrics)

    @property
    def metric_columns(self) -> list[str]:
        cols = list(self.metrics)
        if self.solids:
            cols += [m for m, spec in METRICS.items() if spec[3] == "solids" and m not in cols]
        return cols

    def settings(self) -> dict:
        """What every row of a results folder was evaluated with (a folder holds one setting)."""
        return {"metrics": self.metric_columns, "check_3d": self.check_3d, "solids": self.solids}

    # -------------------------------------------------------------- sampling
    def n_designs(self) -> int:
        if not self.parameters:
            n = 0
        elif self.sampling == "grid":
            n = math.prod(p.grid_size() for p in self.parameters)
        else:
            n = self.samples_n or 0
        return n + len(self.explicit)

    def check_sampling(self) -> None:
        """Refuse (exit 2) a study that cannot be sampled: no designs, or a grid over a range without steps."""
        if self.sampling == "grid":
            for p in self.parameters:
                if p.values is None and p.steps is None and p.step is None:
                    p.grid()                         # raises, naming the parameter
        if self.n_designs() == 0:
            raise DesignError("parameters", None, "the study has no designs: give [parameters] or [[designs]]")

    def points(self) -> list[dict[str, Any]]:
        """The sampled inputs, in order: sampled (grid or random) first, then the explicit designs."""
        pts: list[dict[str, Any]] = []
        if self.parameters:
            if self.sampling == "grid":
                grids = [p.grid() for p in self.parameters]
                for combo in itertools.product(*grids):
                    pts.append({p.key: v for p, v in zip(self.parameters, combo)})
            else:
                U = _unit_samples(self.sampling, self.samples_n, len(self.parameters), self.seed)
                for u in U:
                    pts.append({p.key: p.at(float(x)) for p, x in zip(self.parameters, u)})
        pts += [dict(d) for d in self.explicit]
        return pts

    def make_design(self, inputs: dict[str, Any]) -> Design:
        """The design for these inputs, built and validated as a design file would be."""
        if getattr(self, "_base_dict", None) is None or self._base_dict[0] is not self.base:
            self._base_dict = (self.base, self.base.to_dict())
        data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in self._base_dict[1].items()}
        if self.angles is not None:
            data.setdefault("check", {})["angles"] = self.angles
        for key, value in inputs.items():
            section, name = key.split(".", 1)
            data.setdefault(section, {})[name] = value
        return Design.from_dict(data, source=f"study {self.name}")

    def sample(self, index: int, inputs: dict[str, Any]) -> Sample:
        try:
            design = self.make_design(inputs)
        except DesignError as err:
            return Sample(index, inputs, None, _refused_key(self.base, inputs), str(err))
        return Sample(index, inputs, design, design_key(design))

    def samples(self) -> list[Sample]:
        return [self.sample(i, p) for i, p in enumerate(self.points())]

    def map_axes(self) -> list[str]:
        numeric = [p.key for p in self.parameters if p.kind != "str"]
        return list(self.axes) if self.axes else numeric[:2]


_DEFAULT_METRICS = tuple(m for m, spec in METRICS.items() if spec[3] != "solids")


def _unit_samples(method: str, n: int, d: int, seed: int):
    """n points in [0, 1)^d: independent uniform, scrambled Sobol or Latin hypercube, seeded."""
    import warnings

    import numpy as np
    if method == "random":
        return np.random.default_rng(seed).random((n, d))
    from scipy.stats import qmc
    if method == "sobol":
        engine = qmc.Sobol(d, scramble=True, rng=seed)
        with warnings.catch_warnings():          # n need not be a power of two
            warnings.simplefilter("ignore")
            return engine.random(n)
    return qmc.LatinHypercube(d, rng=seed).random(n)


# ------------------------------------------------------------------ loading
def load_study(path: str | Path) -> Study:
    """Read and validate a study file (DesignError, exit 2, on anything wrong)."""
    path = Path(path)
    if not path.exists():
        raise DesignError("study file", str(path), "no such file")
    if path.is_dir():
        raise DesignError("study file", str(path), "is a folder, not a file")
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_DESIGN_BYTES + 1)
    except OSError as err:
        raise DesignError("study file", str(path), f"cannot be read: {err.strerror or err}") from err
    if len(raw) > MAX_DESIGN_BYTES:
        raise DesignError("study file", str(path), f"is over {MAX_DESIGN_BYTES} bytes")
    try:
        data = tomllib.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError as err:
        raise DesignError("study file", str(path), f"is not UTF-8 text (byte {err.start})") from err
    except tomllib.TOMLDecodeError as err:
        raise DesignError("study file", str(path), f"is not valid TOML: {err}") from err
    except RecursionError as err:
        raise DesignError("study file", str(path), "is not valid TOML: nested too deeply") from err
    return study_from_dict(data, path=path)


def _table(data: dict, key: str) -> dict:
    t = data.get(key, {})
    if not isinstance(t, dict):
        raise DesignError(key, t, f"must be a table ([{key}])")
    return t


def _int(where: str, v, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise DesignError(where, v, f"must be a whole number in [{lo}, {hi}]")
    return v


def _bool(where: str, v) -> bool:
    if not isinstance(v, bool):
        raise DesignError(where, v, "must be true or false")
    return v


def study_from_dict(data: dict, path: Path | None = None) -> Study:
    """A :class:`Study` from a parsed study file (``path`` anchors a relative base design)."""
    if not isinstance(data, dict):
        raise DesignError("study file", type(data).__name__, "must be a TOML table")
    _check_keys(data, _TOP, "")
    st = _table(data, "study")
    _check_keys(st, _STUDY_KEYS, "study.")
    name = st.get("name", path.stem if path is not None else "study")
    try:
        _check_name(name)
    except DesignError as err:
        raise DesignError("study.name", name, err.reason) from None
    # ---- base design: a file (relative to the study file), the built-in one, and [base] tables over it
    base_file = st.get("base")
    if base_file is not None:
        if not isinstance(base_file, str) or not base_file:
            raise DesignError("study.base", base_file, "must be the path of a design file")
        bp = Path(base_file).expanduser()
        if not bp.is_absolute() and path is not None:
            bp = path.parent / bp
        try:
            base = load_design(bp)
        except DesignError as err:
            raise DesignError("study.base", base_file, str(err)) from None
        source = str(base_file)
    else:
        base = load_design(None)
        source = "the built-in design (wei2025)"
    inline = _table(data, "base")
    if inline:
        merged = base.to_dict()
        for k, v in inline.items():
            if isinstance(v, dict) and isinstance(merged.get(k), dict):
                merged[k] = {**merged[k], **v}
            else:
                merged[k] = v
        try:
            base = Design.from_dict(merged, source="[base]")
        except DesignError as err:
            raise DesignError(f"base.{err.parameter}", err.value, err.reason) from None
        source += " with [base] tables"
    # ---- parameters
    fields_by_key = _design_fields()
    params: list[Parameter] = []
    flat = _flatten(_table(data, "parameters"), leaf=lambda v: bool(set(v) & _SPEC_KEYS))
    for key, spec in flat.items():
        fld = _design_key(key, spec, fields_by_key, "parameters.")
        params.append(_parameter(key, spec, fld))
    sampling = st.get("sampling", "grid")
    if sampling not in SAMPLINGS:
        near = difflib.get_close_matches(str(sampling), SAMPLINGS, n=1, cutoff=0.5)
        raise DesignError("study.sampling", sampling, f"must be one of {', '.join(SAMPLINGS)}"
                          + (f"; did you mean '{near[0]}'?" if near else ""))
    samples_n = st.get("samples")
    if samples_n is not None:
        samples_n = _int("study.samples", samples_n, 1, MAX_DESIGNS)
    if sampling != "grid" and params and samples_n is None:
        raise DesignError("study.samples", None, f"sampling = '{sampling}' needs samples = N")
    seed = _int("study.seed", st.get("seed", 0), 0, 2**32 - 1)
    # ---- explicit designs
    designs = data.get("designs", [])
    if isinstance(designs, dict):
        designs = [designs]
    if not isinstance(designs, list) or not all(isinstance(d, dict) for d in designs):
        raise DesignError("designs", designs, "must be an array of tables ([[designs]])")
    explicit = []
    for i, d in enumerate(designs):
        row = {}
        for key, value in _flatten(d).items():
            fld = _design_key(key, value, fields_by_key, f"designs[{i}].")
            row[key] = _coerce(f"designs[{i}].{key}", fld, value)
        explicit.append(row)
    # ---- evaluation
    ev = _table(data, "evaluate")
    _check_keys(ev, _EVAL_KEYS, "evaluate.")
    metrics = ev.get("metrics", list(_DEFAULT_METRICS))
    if not isinstance(metrics, list) or not metrics or not all(isinstance(m, str) for m in metrics):
        raise DesignError("evaluate.metrics", metrics, "must be a non-empty list of metric names")
    for m in metrics:
        if m not in METRICS:
            near = difflib.get_close_matches(m, sorted(METRICS), n=1, cutoff=0.5)
            raise DesignError("evaluate.metrics", m, "unknown metric" + (f"; did you mean '{near[0]}'?" if near
                                                                          else f"; one of {', '.join(METRICS)}"))
    metrics = list(dict.fromkeys(metrics))
    angles = ev.get("angles")
    if angles is not None:
        from ..design import check_angles
        angles = check_angles("evaluate.angles", angles)
    check_3d = _bool("evaluate.check_3d", ev.get("check_3d", False))
    solids = _bool("evaluate.solids", ev.get("solids", False))
    if solids:
        metrics = [m for m in metrics if METRICS[m][3] != "solids"]
    elif any(METRICS[m][3] == "solids" for m in metrics):
        solids = True
        metrics = [m for m in metrics if METRICS[m][3] != "solids"]
    study = Study(name=name, path=path, base=base, base_source=source, parameters=params, sampling=sampling,
                  samples_n=samples_n, seed=seed, explicit=explicit, metrics=metrics, angles=angles,
                  check_3d=check_3d, solids=solids)
    # ---- optimisation
    op = _table(data, "optimize")
    _check_keys(op, _OPT_KEYS, "optimize.")
    study.trials = _int("optimize.trials", op.get("trials", 32), 1, 100_000)
    study.best = _int("optimize.best", op.get("best", 5), 1, 1000)
    study.opt_seed = _int("optimize.seed", op.get("seed", seed), 0, 2**32 - 1)
    study.allow_interference = _bool("optimize.allow_interference", op.get("allow_interference", False))
    sampler = op.get("sampler", "auto")
    if sampler not in SAMPLERS:
        raise DesignError("optimize.sampler", sampler, f"must be one of {', '.join(SAMPLERS)}")
    study.sampler = sampler
    numeric_metrics = [m for m in study.metric_columns]
    for i, o in enumerate(_list_of_tables(op, "objectives")):
        _check_keys(o, {"metric", "goal"}, f"optimize.objectives[{i}].")
        m = _metric_name(o.get("metric"), f"optimize.objectives[{i}].metric", numeric_metrics)
        goal = o.get("goal", "minimize")
        if goal not in ("minimize", "maximize"):
            raise DesignError(f"optimize.objectives[{i}].goal", goal, "must be 'minimize' or 'maximize'")
        study.objectives.append(Objective(m, goal))
    for i, c in enumerate(_list_of_tables(op, "constraints")):
        _check_keys(c, {"metric", "min", "max"}, f"optimize.constraints[{i}].")
        m = _metric_name(c.get("metric"), f"optimize.constraints[{i}].metric", numeric_metrics)
        lo, hi = c.get("min"), c.get("max")
        for k, v in (("min", lo), ("max", hi)):
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)):
                raise DesignError(f"optimize.constraints[{i}].{k}", v, "must be a finite number")
        if lo is None and hi is None:
            raise DesignError(f"optimize.constraints[{i}]", c, "give min, max or both")
        study.constraints.append(Constraint(m, None if lo is None else float(lo), None if hi is None else float(hi)))
    # ---- figures
    fg = _table(data, "figures")
    _check_keys(fg, _FIG_KEYS, "figures.")
    if "axes" in fg:
        axes = fg["axes"]
        pkeys = [p.key for p in params if p.kind != "str"] + [k for k in study.input_columns if k not in
                                                               [p.key for p in params]]
        if not (isinstance(axes, list) and len(axes) == 2 and all(a in pkeys for a in axes)):
            raise DesignError("figures.axes", axes,
                              f"must be two of the study's numeric parameters ({', '.join(pkeys)})")
        study.axes = list(axes)
    if "maps" in fg:
        maps = fg["maps"]
        if not isinstance(maps, list) or not all(isinstance(m, str) and m in study.metric_columns for m in maps):
            raise DesignError("figures.maps", maps, f"must list recorded metrics ({', '.join(study.metric_columns)})")
        study.maps = list(maps)
    n = study.n_designs()
    if n > MAX_DESIGNS:
        raise DesignError("parameters", n, f"the study has {n} designs; at most {MAX_DESIGNS}")
    return study


def _list_of_tables(op: dict, key: str) -> list[dict]:
    v = op.get(key, [])
    if isinstance(v, dict):
        v = [v]
    if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
        raise DesignError(f"optimize.{key}", v, "must be a list of tables, e.g. [{ metric = \"...\" }]")
    return v


def _metric_name(m, where: str, recorded: list[str]) -> str:
    if m not in recorded:
        near = difflib.get_close_matches(str(m), recorded, n=1, cutoff=0.5)
        raise DesignError(where, m, "must be a metric the study records (evaluate.metrics)"
                          + (f"; did you mean '{near[0]}'?" if near else f": {', '.join(recorded)}"))
    return m


# ------------------------------------------------------------------ the commented template
def study_template(name: str = "my-study", base: str | None = None) -> str:
    """A commented study file: the paper's §3.1 as a ρa × ρf grid, every key explained."""
    base_line = (f'base = "{base}"          # the design to start from, relative to this file'
                 if base else '# base = "my-drive.toml"   # a design file to start from, relative to this file; '
                              'default: the built-in design (the paper\'s)')
    metric_lines = "\n".join(f"#   {m:<34} {spec[2]}" + (f", {spec[1]}" if spec[1] else "")
                             for m, spec in METRICS.items())
    return f"""\
# hdgear study file: many designs through the same solve and check (`hdgear study THIS.toml`),
# or a search for the best ones (`hdgear optimize THIS.toml`). Lines starting with '#' are comments.
# Every sampled design is validated like a design file; a refused one is recorded with its reason.

[study]
name = "{name}"    # results go to outputs/studies/<name> (or -o DIR)
{base_line}
sampling = "grid"            # grid (every combination) | random | sobol | lhs (seeded, scipy.stats.qmc)
# samples = 64               # how many designs random, sobol and lhs draw
seed = 0                     # seed of random, sobol and lhs

# [base.tooth]               # design tables set over the base design, exactly as in a design file
# delta_deg = 6.0

[parameters]                 # each a design key "section.key" and how it varies:
# values = [a, b, c]         every value (grid) or one of them, uniformly (random methods)
# range = [low, high]        with steps = N (N evenly spaced) or step = D for a grid; the whole
#                            range for random methods and for the optimiser; log = true: log-spaced
"tooth.rho_a" = {{ range = [0.50, 0.70], steps = 5 }}      # mm, the paper's design has 0.60
"tooth.rho_f" = {{ range = [0.54, 0.74], steps = 5 }}      # mm, the paper's design has 0.64

# [[designs]]                # explicit designs, evaluated after the sampled ones (keys as above)
# "gear.z_flex" = 100
# "gear.z_circ" = 102

[evaluate]
# the metrics recorded for every design (default: all but the solids' volumes):
{metric_lines}
metrics = ["profile_gap_23_mm", "cs_max_curvature_per_mm", "cs_conjugate_max_curvature_per_mm",
           "engaged_teeth", "engaged_min", "min_clearance_mm", "max_penetration_mm", "interference",
           "lost_motion_arcmin"]
angles = 8                   # wave-generator angles of the check (sets check.angles of every design)
check_3d = false             # also the 3D manifold3d check (the 2D polygon check always runs)
solids = false               # also build the three solids and record their volumes (slow)

[optimize]                   # for `hdgear optimize` (optuna; evaluations on the same Dask workers)
trials = 32                  # designs evaluated by the search
sampler = "auto"             # auto (TPE) | tpe | nsga2 | random
seed = 0
best = 5                     # best designs written as design files (the Pareto front's, for several objectives)
allow_interference = false   # false: an interfering design is never among the best
objectives = [{{ metric = "lost_motion_arcmin", goal = "minimize" }},
              {{ metric = "engaged_teeth", goal = "maximize" }}]
constraints = [{{ metric = "engaged_min", min = 80 }}]   # min and/or max on recorded metrics

[figures]
axes = ["tooth.rho_a", "tooth.rho_f"]    # the two parameters of the maps (default: the first two)
maps = ["profile_gap_23_mm"]             # metrics drawn as maps over a two-parameter grid (Fig. 6)
"""


def write_template(args) -> int:
    """``hdgear init --study``: write the commented study file (refusing to overwrite without --force)."""
    import os

    from ..commands import out
    from ..fileio import write_user_file

    name = args.name if args.name != "my-drive" else "my-study"
    if name.endswith(".toml"):
        name = name[:-5]
    path = Path(args.output) if args.output else Path(f"{name}.toml")
    stem = Path(name).name
    try:
        _check_name(stem)
    except DesignError as err:
        raise DesignError("name", stem, err.reason) from None
    if path.is_dir():
        raise DesignError("output file", str(path), "is a folder; give a file name")
    if path.exists() and not args.force:
        raise DesignError("output file", str(path), "exists already; use --force to overwrite it")
    base = None
    if args.source is not None:
        load_design(args.source)                     # refuse a bad design before writing anything
        src = Path(args.source).resolve()
        try:
            base = os.path.relpath(src, path.resolve().parent)
        except ValueError:
            base = str(src)
    text = study_template(stem, base)
    write_user_file(path, text, check=lambda tmp: study_from_dict(tomllib.loads(text), path=path))  # loads back
    out(f"wrote {path}: edit it, then run `hdgear study {path}` (or `hdgear optimize {path}`)")
    return 0
