"""Reading a sweep description and expanding it into cases."""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import numbers
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from pcsim.config import SCHEMA, Config, ConfigError, load_config_dict
from pcsim.config.core import apply_overrides as _apply_overrides
from pcsim.config.schema import _unknown, format_value
from pcsim.config.sweep import SWEEP_SCHEMA
from pcsim.resources import check_resources
from pcsim.study.spec import base_config, read_toml

__all__ = ["SweepCase", "Sweep", "load_sweep", "case_hash", "expand_range"]

_RANGE_KEYS = ({"start", "stop", "step"}, {"start", "stop", "num"}, {"start", "stop"})


@dataclass(frozen=True)
class SweepCase:
    index: int                  # position in the expansion (readable, not stable)
    id: str                     # stable: a hash of the overrides (the case directory name)
    overrides: dict[str, Any]   # swept keys (and the seed key) -> validated value
    seed: int | None
    config: Config | None       # None when the combination is invalid
    error: str = ""             # why the config is invalid


@dataclass
class Sweep:
    params: dict[str, Any]       # the validated [sweep] keys
    keys: list[str]              # swept keys, in order (catalog columns)
    cases: list[SweepCase]
    base: dict[str, Any]         # raw base case config (file + inline)
    source: str
    text: str
    base_text: str = ""
    axes: dict[str, list] = field(default_factory=dict)  # product/zip: key -> values

    @property
    def eval_params(self) -> dict[str, Any]:
        """Evaluation keys of the sweep itself: none any more. Each case is evaluated as its
        config's [evaluation] section says, and that section is part of the case config
        that decides whether a finished case is current."""
        return {}


def case_hash(overrides: Mapping[str, Any]) -> str:
    """Stable case id: 12 hex digits of the SHA-256 of the canonical JSON of the overrides."""
    text = json.dumps({k: overrides[k] for k in sorted(overrides)}, sort_keys=True,
                      separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]


def _tidy(x: float) -> float:
    """start + i * step with the float noise removed (0.30000000000000004 -> 0.3)."""
    return float(f"{x:.12g}")


def _is_num(x: Any) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def expand_range(table: Mapping[str, Any], key: str) -> tuple[list, list[tuple[str, str]]]:
    """``{start, stop, step}`` (stop included when on the grid; step 1 if omitted) or
    ``{start, stop, num}`` (evenly spaced, both ends) -> (values, errors naming ``key``)."""
    given = set(table)
    if given not in _RANGE_KEYS:
        return [], [(key, "a range is a table {start, stop, step} or {start, stop, num}, got "
                          f"keys {', '.join(sorted(map(str, given))) or 'none'}")]
    errors = [(f"{key}.{k}", f"expected a number, got {format_value(table[k])}")
              for k in sorted(given) if not _is_num(table[k])
              or (isinstance(table[k], float) and not math.isfinite(table[k]))]
    if errors:
        return [], errors
    start, stop = table["start"], table["stop"]
    if "num" in table:
        num = table["num"]
        if not isinstance(num, int) or isinstance(num, bool) or num < 1:
            return [], [(f"{key}.num", f"must be an integer >= 1, got {format_value(num)}")]
        if num == 1:
            return [start], []
        return [_tidy(start + i * (stop - start) / (num - 1)) for i in range(num)], []
    step = table.get("step", 1)
    if step == 0 or (stop - start) * step < 0:
        return [], [(f"{key}.step", f"must be nonzero and go from start ({start!r}) towards "
                                    f"stop ({stop!r}), got {step!r}")]
    n = int(math.floor((stop - start) / step * (1 + 1e-12) + 1e-9)) + 1
    if n > 10_000_000:
        return [], [(f"{key}.step", f"gives {n} values; too many")]
    if all(isinstance(table.get(k, 1), int) for k in ("start", "stop", "step")):
        return [start + i * step for i in range(n)], []
    return [_tidy(start + i * step) for i in range(n)], []


def _axis_values(raw: Any, key: str) -> tuple[list, list[tuple[str, str]]]:
    if isinstance(raw, Mapping):
        return expand_range(raw, key)
    if isinstance(raw, list):
        return list(raw), []
    return [], [(key, f"expected a list of values or a range table, got {format_value(raw)}")]


def _check_key(key: str, where: str) -> tuple[Any, list[tuple[str, str]]]:
    """The Param of a case-config key, or an error naming ``where``."""
    section, dot, name = key.partition(".")
    if not dot or not section or not name or "." in name:
        return None, [(where, "expected a dotted case-config key section.key")]
    try:
        sec = SCHEMA.section(section)
    except KeyError:
        return None, [(where, _unknown("section", section, [s.name for s in SCHEMA.sections]))]
    try:
        return sec.param(name), []
    except KeyError:
        return None, [(where, _unknown("key", name, [p.name for p in sec.params]))]


def _check_values(param: Any, values: list, where: str) -> tuple[list, list[tuple[str, str]]]:
    """Each value held to the parameter's type and bounds -> (normalised values, errors)."""
    out, errors = [], []
    for i, value in enumerate(values):
        checked, problems = param.validate(value)
        for suffix, reason in problems:
            errors.append((f"{where}[{i}]{suffix}", reason))
        out.append(list(checked) if isinstance(checked, tuple) else checked)
    return out, errors


def _flat_overrides(table: Mapping[str, Any]) -> dict[str, Any]:
    """Axis/case tables: ``{"busbar": {"span_length": v}}`` or ``{"busbar.span_length": v}``
    -> dotted keys; a range table (or any value) under a dotted key is kept whole."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        if isinstance(v, Mapping) and "." not in k and set(v) not in _RANGE_KEYS:
            for k2, v2 in v.items():
                out[f"{k}.{k2}"] = v2
        else:
            out[k] = v
    return out


def load_sweep(path: str | os.PathLike, overrides: Mapping[str, Any] | None = None) -> Sweep:
    """Read, validate and expand a sweep file into its cases.

    ``overrides``: dotted ``sweep.*`` keys or case-config keys (applied to the base
    config).  Errors of the description (unknown or malformed keys, empty axes, values
    out of a parameter's bounds) are raised together as one :class:`ConfigError` naming
    each key (``sweep.axes.busbar.span_length[2]: must be > 0 m, got -1.0``); a
    combination of valid values that fails the case-config checks becomes an invalid
    case (recorded in the catalog; the sweep goes on).
    """
    source = os.fspath(path)
    data, text = read_toml(source)

    errors: list[tuple[str, str]] = []
    raw = data.pop("sweep", None)
    if not isinstance(raw, Mapping):
        raise ConfigError([("sweep", "required: a [sweep] table (see docs/config.md, "
                                     "'Sweep configuration')")], source)
    raw = dict(raw)
    axes_raw = raw.pop("axes", {})
    cases_raw = raw.pop("case", [])
    overrides = dict(overrides or {})
    sweep_over = {k: v for k, v in overrides.items() if k.startswith("sweep.")}
    case_over = {k: v for k, v in overrides.items() if not k.startswith("sweep.")}
    for key, value in sweep_over.items():
        raw[key.partition(".")[2]] = value
    if overrides:
        source += " with overrides"
    from pcsim.config.study import moved_keys

    errors.extend(moved_keys("sweep", raw))
    if isinstance(raw.get("seeds"), Mapping):
        seeds, errs = expand_range(raw["seeds"], "sweep.seeds")
        errors.extend(errs)
        raw["seeds"] = seeds if not errs else []
    try:
        params = SWEEP_SCHEMA.validate({"sweep": raw}, source)["sweep"]
    except ConfigError as exc:
        raise ConfigError(errors + exc.errors, source) from None
    params = {k: list(v) if isinstance(v, tuple) else v for k, v in params.items()}
    mode, seed_key = params["mode"], params["seed_key"]

    seeds: list[int | None] = [None]
    if seed_key:
        param, errs = _check_key(seed_key, "sweep.seed_key")
        errors.extend(errs)
        if param is not None and params["seeds"]:
            seeds, errs = _check_values(param, params["seeds"], "sweep.seeds")
            errors.extend(errs)

    # Axes (product, zip) or explicit cases (list).
    combos: list[dict[str, Any]] = []
    keys: list[str] = []
    axes: dict[str, list] = {}
    if not isinstance(axes_raw, Mapping):
        errors.append(("sweep.axes", "expected a table of axes: dotted key = list or range"))
        axes_raw = {}
    if not isinstance(cases_raw, list) or not all(isinstance(c, Mapping) for c in cases_raw):
        errors.append(("sweep.case", "expected [[sweep.case]] tables"))
        cases_raw = []
    if mode == "list":
        if axes_raw:
            errors.append(("sweep.axes", "not used with sweep.mode = 'list' (give the cases "
                                         "as [[sweep.case]] tables)"))
        if not cases_raw:
            errors.append(("sweep.case", "sweep.mode = 'list' needs [[sweep.case]] tables"))
        for i, table in enumerate(cases_raw):
            combo = {}
            for key, value in _flat_overrides(table).items():
                where = f"sweep.case[{i}].{key}"
                param, errs = _check_key(key, where)
                errors.extend(errs)
                if param is None:
                    continue
                if key == seed_key and params["seeds"]:
                    errors.append((where, "is sweep.seed_key; the seeds come from sweep.seeds"))
                    continue
                checked, problems = param.validate(value)
                errors.extend((where + s, r) for s, r in problems)
                if not problems:
                    combo[key] = list(checked) if isinstance(checked, tuple) else checked
                    if key not in keys:
                        keys.append(key)
            combos.append(combo)
    else:
        if cases_raw:
            errors.append(("sweep.case", f"only used with sweep.mode = 'list' "
                                         f"(sweep.mode is {mode!r})"))
        for key, value in _flat_overrides(axes_raw).items():
            where = f"sweep.axes.{key}"
            param, errs = _check_key(key, where)
            errors.extend(errs)
            if param is None:
                continue
            if key == seed_key and params["seeds"]:
                errors.append((where, "is sweep.seed_key; give the seeds as sweep.seeds"))
                continue
            if param.type is list and isinstance(value, list) and value and not all(
                    isinstance(v, list) for v in value):
                errors.append((where, f"{key} is a list parameter: give a list of lists"))
                continue
            values, errs = _axis_values(value, where)
            errors.extend(errs)
            if errs:
                continue
            if not values:
                errors.append((where, "empty axis: give at least one value"))
                continue
            values, errs = _check_values(param, values, where)
            errors.extend(errs)
            hashable = [json.dumps(v) for v in values]
            dup = sorted({h for h in hashable if hashable.count(h) > 1})
            if dup:
                errors.append((where, f"values must be distinct, repeated: {', '.join(dup)}"))
            axes[key] = values
            keys.append(key)
        if not axes and not errors:
            errors.append(("sweep.axes", "required: at least one axis "
                                         "(\"section.key\" = [values] or {start, stop, step})"))
        if mode == "zip" and len({len(v) for v in axes.values()}) > 1:
            errors.append(("sweep.axes", "sweep.mode = 'zip' needs axes of one length, got "
                           + ", ".join(f"{k}: {len(v)}" for k, v in axes.items())))
    if errors:
        raise ConfigError(errors, source)
    if mode == "product":
        n = math.prod(len(v) for v in axes.values()) * len(seeds)
        if n > params["max_cases"]:
            raise ConfigError([("sweep.axes", f"{n} cases, more than sweep.max_cases "
                                              f"({params['max_cases']})")], source)
        combos = [dict(zip(axes, vals)) for vals in itertools.product(*axes.values())]
    elif mode == "zip":
        combos = [dict(zip(axes, vals)) for vals in zip(*axes.values())]
    if len(combos) * len(seeds) > params["max_cases"]:
        raise ConfigError([("sweep", f"{len(combos) * len(seeds)} cases, more than "
                                     f"sweep.max_cases ({params['max_cases']})")], source)

    # A --set of a key the sweep itself sets per case would be silently replaced.
    swept = set(keys) | ({seed_key} if seed_key and params["seeds"] else set())
    for key in case_over:
        section, _, name = key.partition(".")
        try:
            group = {f"{section}.{n}" for n in SCHEMA.section(section).group(name)}
        except KeyError:
            group = {key}
        hit = sorted(group & swept)
        if hit:
            errors.append((key, f"swept by the sweep ({hit[0]} in sweep.axes, sweep.case or "
                                "sweep.seeds), so an override of the base config would be "
                                "ignored; change the sweep instead"))

    base, base_text = base_config(os.path.dirname(os.path.abspath(os.fspath(path))),
                                  params["base"], "sweep", data, case_over, errors)
    if errors:
        raise ConfigError(errors, source)
    cases: list[SweepCase] = []
    for combo in combos:
        for seed in seeds:
            over = dict(combo)
            if seed is not None:
                over[seed_key] = seed
            cid = case_hash(over)
            data_c = copy.deepcopy(base)
            _apply_overrides(data_c, over)
            try:
                cfg, err = load_config_dict(data_c, source=f"{source} [{cid}]"), ""
                check_resources(cfg)  # what `pcsim run` refuses is an invalid case here
            except ConfigError as exc:
                cfg, err = None, "invalid configuration: " + "; ".join(
                    f"{k}: {r}" for k, r in exc.errors)
            if seed is None and cfg is not None and seed_key and seed_key in cfg:
                seed = cfg[seed_key]
            cases.append(SweepCase(len(cases), cid, over, seed, cfg, err))
    if cases and all(c.config is None for c in cases):
        # Nothing could run: a mistake of the base config rather than of one combination.
        raise ConfigError([(f"every case, e.g. {cases[0].id}", cases[0].error)], source)
    ids = [c.id for c in cases]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise ConfigError([("sweep.case", f"cases repeated (same values): ids {', '.join(dup)}")],
                          source)
    return Sweep(params=params, keys=keys, cases=cases, base=base, source=source, text=text,
                 base_text=base_text, axes=axes)
