"""Reading an identification file: the study it runs, the free parameters, the targets."""

from __future__ import annotations

import csv
import math
import numbers
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from pcsim.config import Config, ConfigError
from pcsim.config.identify import IDENTIFY_SCHEMA
from pcsim.config.schema import format_value
from pcsim.metrics.evaluation import PEAK_KEYS, STAT_KEYS
from pcsim.study.spec import Study, _case_config, case_id, load_study, read_toml

__all__ = ["FreeParameter", "Target", "Identification", "load_identification", "METRICS"]

# What a target may name: the scalar indices every case's evaluation produces.
METRICS = tuple(STAT_KEYS + PEAK_KEYS)
_PARAM_KEYS = {"lower", "upper", "scale", "models", "basis"}
_TARGET_KEYS = {"model", "speed_kmh", "metric", "value", "sigma", "basis"}
_MEASUREMENT_KEYS = {"file", "model", "speed_kmh", "metrics", "sigma", "basis"}


@dataclass(frozen=True)
class FreeParameter:
    key: str                   # dotted case-config key
    lower: float
    upper: float
    scale: str                 # 'linear' or 'log'
    models: tuple[str, ...]    # the models whose cases it is applied to
    basis: str                 # why these bounds
    unit: str


@dataclass(frozen=True)
class Target:
    model: str
    speed_kmh: float
    metric: str
    value: float
    sigma: float               # the target value's own uncertainty (same unit)
    basis: str
    source: str                # where it was given (table, file row, measurement)

    @property
    def group(self) -> tuple[float, str]:
        return (self.speed_kmh, self.model)

    @property
    def label(self) -> str:
        return f"{self.metric} {self.model} {self.speed_kmh:g} km/h"


@dataclass
class Identification:
    params: dict[str, Any]          # validated [identify] keys
    study: Study                    # the study (with identify.seeds), every case validated
    parameters: list[FreeParameter]
    targets: list[Target]
    source: str
    text: str
    study_dir: str = ""
    units: dict[str, str] = field(default_factory=dict)  # metric -> unit

    @property
    def seeds(self) -> list[int]:
        return list(self.study.params["seeds"])

    @property
    def groups(self) -> list[tuple[float, str]]:
        """(speed, model) of the targets, in the study's order."""
        want = {t.group for t in self.targets}
        return [(s, m) for s in self.study.params["speeds_kmh"]
                for m in self.study.params["models"] if (s, m) in want]

    def planned_cases(self) -> int:
        """Cases the search runs at most: design, rounds, sensitivities (every target
        group each) and the cross-validation (one group each)."""
        d = len(self.parameters)
        points = (self.params["initial_points"] or 4 * d + 1) + self.params["iterations"] + d
        per_point = len(self.groups) * len(self.seeds)
        speeds = {s for s, _ in self.groups}
        cv = per_point if self.params["cross_validate"] and len(speeds) > 1 else 0
        return points * per_point + cv + len(self.groups) * len(self.params["noise_seeds"])

    def case_configs(self, values: Mapping[str, float], groups=None, seeds=None
                     ) -> list[tuple[str, float, str, int, Config, dict]]:
        """(case id, speed, model, seed, config, overrides) of every case that parameter
        set ``values`` (key -> value) runs, for ``groups`` (default: every target group) and
        ``seeds`` (default: the fit seeds)."""
        st = self.study
        out = []
        for speed, model in (groups if groups is not None else self.groups):
            over = dict(st.models[model]["overrides"])
            for p in self.parameters:
                if model in p.models:
                    over[p.key] = float(values[p.key])
            for seed in (seeds if seeds is not None else st.params["seeds"]):
                o = {**over, st.params["speed_key"]: speed}
                if st.params["seed_key"]:
                    o[st.params["seed_key"]] = seed
                cid = case_id(speed, model, seed)
                cfg = _case_config(st.base, o, st.params, speed, seed,
                                   f"{self.source} [{cid}]", self.study_dir)
                out.append((cid, speed, model, seed, cfg, o))
        return out


def _num(x: Any) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool) and math.isfinite(float(x))


def _parameters(raw: Any, study: Study, errors: list) -> list[FreeParameter]:
    from pcsim.sweep.spec import _check_key

    if not isinstance(raw, Mapping) or not raw:
        errors.append(("identify.parameters", "empty: give at least one free parameter as a "
                       "table [identify.parameters.\"section.key\"] with lower, upper and basis"))
        return []
    swept = {study.params["speed_key"]: "study.speeds_kmh"}
    if study.params["seed_key"]:
        swept[study.params["seed_key"]] = "study.seeds"
    models = list(study.params["models"])
    out = []
    flat: dict[str, Any] = {}
    for key, table in raw.items():  # "pantograph.head_mass" or [identify.parameters.pantograph]
        if isinstance(table, Mapping) and "." not in key and not (set(table) & _PARAM_KEYS):
            for k2, t2 in table.items():
                flat[f"{key}.{k2}"] = t2
        else:
            flat[key] = table
    for key, table in flat.items():
        where = f"identify.parameters.{key}"
        param, errs = _check_key(key, where)
        if errs:
            errors.extend(errs)
            continue
        if not isinstance(table, Mapping):
            errors.append((where, "expected a table {lower, upper, basis[, scale, models]}"))
            continue
        for k in sorted(set(table) - _PARAM_KEYS):
            errors.append((f"{where}.{k}", f"unknown key; expected {', '.join(sorted(_PARAM_KEYS))}"))
        if param.type is not float:
            errors.append((where, f"only real-valued parameters can be fitted; {key} is "
                                  f"{param.type.__name__}"))
            continue
        if key in swept:
            errors.append((where, f"set per case by the study ({swept[key]})"))
            continue
        bounds = {}
        for b in ("lower", "upper"):
            v = table.get(b)
            if v is None:
                errors.append((f"{where}.{b}", "required"))
                continue
            if not _num(v):
                errors.append((f"{where}.{b}", f"expected a finite number, got {format_value(v)}"))
                continue
            checked, problems = param.validate(float(v))
            if problems:
                errors.extend((f"{where}.{b}", f"outside the parameter's validity: {r}")
                              for _, r in problems)
                continue
            bounds[b] = float(checked)
        scale = table.get("scale", "linear")
        if scale not in ("linear", "log"):
            errors.append((f"{where}.scale", f"must be 'linear' or 'log', got {format_value(scale)}"))
        basis = table.get("basis", "")
        if not isinstance(basis, str) or not basis.strip():
            errors.append((f"{where}.basis", "required: say what the bounds rest on (a cited "
                                            "range, or 'assumed: reason')"))
        pm = table.get("models", models)
        if not isinstance(pm, list) or not pm or not all(isinstance(m, str) for m in pm):
            errors.append((f"{where}.models", "expected a non-empty list of model names"))
            pm = []
        for m in pm:
            if m not in models:
                errors.append((f"{where}.models", f"{m!r} is not in study.models "
                                                  f"({', '.join(models)})"))
            elif key in study.models[m]["overrides"]:
                errors.append((where, f"set by [study.model.{m}] of the study; leave that model "
                                      "out of this parameter's `models` or the override out "
                                      "of the study"))
        if len(bounds) == 2:
            if not bounds["lower"] < bounds["upper"]:
                errors.append((where, f"lower ({bounds['lower']:g}) must be below upper "
                                      f"({bounds['upper']:g})"))
            elif scale == "log" and bounds["lower"] <= 0:
                errors.append((f"{where}.lower", "must be > 0 with scale = 'log'"))
            else:
                out.append(FreeParameter(key, bounds["lower"], bounds["upper"], scale,
                                         tuple(pm), basis.strip() if isinstance(basis, str)
                                         else "", param.unit))
    return out


def _target(row: Mapping[str, Any], where: str, study: Study, errors: list,
            source: str) -> Target | None:
    n = len(errors)
    for k in sorted(set(row) - _TARGET_KEYS):
        errors.append((f"{where}.{k}", f"unknown key; expected {', '.join(sorted(_TARGET_KEYS))}"))
    model, metric = row.get("model"), row.get("metric")
    if model not in study.params["models"]:
        errors.append((f"{where}.model", f"{format_value(model)} is not in study.models "
                                         f"({', '.join(study.params['models'])})"))
    speed = row.get("speed_kmh")
    if not _num(speed) or float(speed) not in study.params["speeds_kmh"]:
        errors.append((f"{where}.speed_kmh", f"{format_value(speed)} is not in study.speeds_kmh "
                       f"({', '.join(format(s, 'g') for s in study.params['speeds_kmh'])})"))
    if metric not in METRICS:
        errors.append((f"{where}.metric", f"{format_value(metric)} is not a metric the "
                       f"evaluation produces ({', '.join(METRICS)})"))
    value, sigma = row.get("value"), row.get("sigma")
    if not _num(value):
        errors.append((f"{where}.value", f"expected a finite number, got {format_value(value)}"))
    if not _num(sigma) or float(sigma) <= 0:
        errors.append((f"{where}.sigma", f"expected a number > 0 (the target's uncertainty, "
                                         f"in its unit), got {format_value(sigma)}"))
    basis = row.get("basis", "")
    if not isinstance(basis, str):
        errors.append((f"{where}.basis", "expected text"))
    if len(errors) > n:
        return None
    return Target(model, float(speed), metric, float(value), float(sigma), basis, source)


def _targets_file(path: str, study: Study, errors: list) -> list[Target]:
    where = "identify.targets_file"
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            rows = list(csv.DictReader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        errors.append((where, f"{path}: cannot read: {exc}"))
        return []
    out = []
    for i, row in enumerate(rows, start=2):
        parsed: dict[str, Any] = {}
        for k, v in row.items():
            if k is None:
                errors.append((f"{where}:{i}", "more fields than the header"))
                continue
            k = k.strip()
            v = (v or "").strip()
            if k in ("speed_kmh", "value", "sigma"):
                try:
                    parsed[k] = float(v)
                except ValueError:
                    parsed[k] = v
            else:
                parsed[k] = v
        t = _target(parsed, f"{where}:{i}", study, errors, f"{os.path.basename(path)} line {i}")
        if t is not None:
            out.append(t)
    if not rows:
        errors.append((where, f"{path}: no rows"))
    return out


def read_signal_file(path: str) -> tuple[Any, dict]:
    """A measured run: a pcsim results file (.nc) or a CSV table with a header whose
    columns are ``t`` (s) and signal names (a trailing ``[unit]`` is dropped)."""
    import numpy as np

    if path.endswith(".nc"):
        from pcsim.io import read_results

        t, signals, _ = read_results(path)
        return np.asarray(t, dtype=float), signals
    with open(path, encoding="utf-8", newline="") as fh:
        reader = csv.reader(fh)
        header = [h.split("[")[0].strip() for h in next(reader)]
        data = np.array([[float(x) for x in row] for row in reader if row], dtype=float)
    if "t" not in header:
        raise ValueError(f"{path}: no column 't' (time in s) in the header")
    cols = {h: data[:, i] for i, h in enumerate(header)}
    return cols.pop("t"), cols


def _measurements(raw: Any, ident_dir: str, study: Study, errors: list) -> list[Target]:
    from pcsim.metrics.evaluation import evaluate_run

    if not isinstance(raw, list) or not all(isinstance(m, Mapping) for m in raw):
        errors.append(("identify.measurement", "expected [[identify.measurement]] tables"))
        return []
    out = []
    for i, m in enumerate(raw):
        where = f"identify.measurement[{i}]"
        for k in sorted(set(m) - _MEASUREMENT_KEYS):
            errors.append((f"{where}.{k}", f"unknown key; expected "
                                           f"{', '.join(sorted(_MEASUREMENT_KEYS))}"))
        metrics, sigma = m.get("metrics", []), m.get("sigma", [])
        if (not isinstance(metrics, list) or not metrics or not isinstance(sigma, list)
                or len(sigma) != len(metrics)):
            errors.append((where, "needs `metrics` (a list of metric names) and `sigma` (one "
                                  "uncertainty per metric)"))
            continue
        model, speed = m.get("model"), m.get("speed_kmh")
        probe = [_target({"model": model, "speed_kmh": speed, "metric": k, "value": 0.0,
                          "sigma": s, "basis": m.get("basis", "")}, f"{where}[{k}]", study,
                         errors, "") for k, s in zip(metrics, sigma)]
        if any(p is None for p in probe):
            continue
        path = os.path.join(ident_dir, str(m.get("file", "")))
        case = next(c for c in study.cases if c.model == model and c.speed_kmh == float(speed))
        try:
            t, signals = read_signal_file(path)
            ev = evaluate_run(t, signals, case.config)
        except (OSError, ValueError, KeyError, IndexError, StopIteration) as exc:
            errors.append((f"{where}.file", f"{path}: cannot evaluate: {str(exc).strip(chr(39))}"))
            continue
        for p in probe:
            v = ev.get(p.metric)
            if v is None or not math.isfinite(float(v)):
                errors.append((f"{where}.metrics", f"{p.metric}: the measurement gives no value"))
                continue
            out.append(Target(p.model, p.speed_kmh, p.metric, float(v), p.sigma,
                              p.basis or f"measured, {os.path.basename(path)}",
                              f"measurement {os.path.basename(path)}"))
    return out


def load_identification(path: str | os.PathLike) -> Identification:
    """Read and validate an identification file: every problem (unknown key, a target the
    metrics do not produce, bounds outside a parameter's validity, no free parameter, ...)
    is raised together as one :class:`ConfigError` naming the key, before anything runs."""
    source = os.fspath(path)
    data, text = read_toml(source)
    raw = data.pop("identify", None)
    if not isinstance(raw, Mapping):
        raise ConfigError([("identify", "required: an [identify] table (see docs/config.md, "
                                        "'Identification')")], source)
    raw = dict(raw)
    for k in list(data):
        raise ConfigError([(k, "unexpected table: an identification file holds [identify] "
                               "only (the case config comes from identify.study)")], source)
    tables = {k: raw.pop(k) for k in ("parameters", "target", "measurement") if k in raw}
    params = IDENTIFY_SCHEMA.validate({"identify": raw}, source)["identify"]
    params = {k: list(v) if isinstance(v, tuple) else v for k, v in params.items()}
    ident_dir = os.path.dirname(os.path.abspath(source))
    study_path = os.path.join(ident_dir, params["study"])
    over = {"study.seeds": params["seeds"]} if params["seeds"] else {}
    try:
        study = load_study(study_path, overrides=over)
    except ConfigError as exc:
        raise ConfigError([(f"identify.study: {k}", r) for k, r in exc.errors], source) from None
    errors: list[tuple[str, str]] = []
    both = sorted(set(params["noise_seeds"]) & set(study.params["seeds"]))
    if both or len(set(params["noise_seeds"])) != len(params["noise_seeds"]):
        errors.append(("identify.noise_seeds", "must be distinct, and not fit seeds "
                       f"({', '.join(map(str, both)) or 'repeated'})"))
    parameters = _parameters(tables.get("parameters"), study, errors)
    targets: list[Target] = []
    raw_targets = tables.get("target", [])
    if not isinstance(raw_targets, list) or not all(isinstance(t, Mapping) for t in raw_targets):
        errors.append(("identify.target", "expected [[identify.target]] tables"))
        raw_targets = []
    for i, row in enumerate(raw_targets):
        t = _target(row, f"identify.target[{i}]", study, errors, f"[[identify.target]] {i}")
        if t is not None:
            targets.append(t)
    if params["targets_file"]:
        targets += _targets_file(os.path.join(ident_dir, params["targets_file"]), study, errors)
    if "measurement" in tables:
        targets += _measurements(tables["measurement"], ident_dir, study, errors)
    if not targets and not errors:
        errors.append(("identify.target", "no targets: give [[identify.target]] tables, "
                                          "identify.targets_file or [[identify.measurement]]"))
    seen: dict[tuple, str] = {}
    for t in targets:
        k = (t.model, t.speed_kmh, t.metric)
        if k in seen:
            errors.append(("identify.target", f"{t.label} given twice ({seen[k]}, {t.source})"))
        seen[k] = t.source
    for t in targets:
        if not any(t.model in p.models for p in parameters) and parameters:
            errors.append(("identify.target", f"{t.label}: no free parameter applies to model "
                                              f"{t.model!r}"))
            break
    if errors:
        raise ConfigError(errors, source)
    ident = Identification(params=params, study=study, parameters=parameters, targets=targets,
                           source=source, text=text,
                           study_dir=os.path.dirname(os.path.abspath(study_path)))
    planned = ident.planned_cases()
    if planned > params["max_runs"]:
        raise ConfigError([("identify.max_runs", f"the search plans about {planned} cases, "
                            f"more than identify.max_runs ({params['max_runs']}); fewer "
                            "seeds, initial points or iterations, or a larger max_runs")],
                          source)
    # Every case at the bounds' corners validates (a combination a model refuses is found
    # here, not after hours of runs): the lower, the upper and the middle of each box.
    try:
        for corner in ("lower", "upper"):
            ident.case_configs({p.key: getattr(p, corner) for p in parameters})
    except ConfigError as exc:
        raise ConfigError([(f"identify.parameters ({corner} bounds): {k}", r)
                           for k, r in exc.errors], source) from None
    return ident
