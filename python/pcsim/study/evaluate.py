"""Metrics of one case and their aggregation over the seeds."""

from __future__ import annotations

import math
import os
import tomllib
from typing import Any

import numpy as np

from pcsim.config import Config, ConfigError, load_config_dict
from pcsim.io import read_results, read_summary
from pcsim.metrics.evaluation import (PEAK_KEYS, STAT_KEYS, evaluate_run, section_force,
                                      uniform_grid)
from pcsim.metrics.paired import paired_difference

from .spec import Case, Study

__all__ = ["STAT_KEYS", "PEAK_KEYS", "PAIRED_KEYS", "PAIRED_FIELDS", "aggregate", "attribution",
           "groups", "evaluate_case", "case_metrics", "paired", "read_case"]

# Indices compared model against model, seed by seed.
PAIRED_KEYS = ("mean", "std", "max", "min", "stat_min", "loss_percent", "low_peak_hz",
               "mid_peak_hz")


def read_case(path: str) -> tuple[np.ndarray, dict, dict]:
    """``read_results`` of a case, on the uniform output grid
    (:func:`pcsim.metrics.evaluation.uniform_grid`)."""
    t, signals, attrs = read_results(path)
    t, signals = uniform_grid(t, signals)
    return t, signals, attrs


def case_metrics(t: np.ndarray, signals: dict, values: Any,
                 units: dict | None = None) -> dict[str, Any]:
    """The evaluation of a run (:func:`pcsim.metrics.evaluate_run`) by its config's
    [evaluation] section; ``values``: the case config (Config or its ``to_dict()``)."""
    return evaluate_run(t, signals, values, units=units)


def _without_evaluation(cfg: Config) -> dict:
    """A case config without [evaluation]: the evaluation never makes results stale."""
    d = cfg.to_dict()
    d.pop("evaluation", None)
    return d


def evaluate_case(study: Study, case: Case, case_dir: str,
                  metrics: dict[str, Any] | None = None) -> dict[str, Any]:
    """Everything the tables need about one case, from its directory.

    ``metrics``: the case's evaluation as its worker made it right after running it, with
    this configuration and this code (:func:`pcsim.study.run.evaluate_case_dir`, handed
    back by the case engine): used instead of reading the results again. Cases done before are
    always evaluated from their results file (the evaluation code may have changed since).

    ``status``: ``ok``, ``failed`` (the run failed or its evaluation did), ``missing``
    (never run into this directory) or ``stale`` (run with another configuration).
    """
    row: dict[str, Any] = {"id": case.id, "speed_kmh": case.speed_kmh, "model": case.model,
                           "seed": case.seed, "status": "missing", "message": "",
                           "wall_time_s": math.nan, "steps": math.nan,
                           "results_file": os.path.join("cases", case.id, "results.nc")}
    res_path = os.path.join(case_dir, "results.nc")
    sum_path = os.path.join(case_dir, "summary.json")
    if not os.path.exists(sum_path):
        row["message"] = "not run (no summary.json)"
        return row
    try:
        summary = read_summary(sum_path)
    except (OSError, ValueError) as exc:
        row.update(status="failed", message=f"unreadable summary.json: {exc}")
        return row
    row["wall_time_s"] = summary.get("wall_time_s") or math.nan
    stats = summary.get("solver_stats") or {}
    row["steps"] = stats.get("steps", math.nan)
    row["solver_stats"] = stats
    if summary.get("status") != "ok" or not os.path.exists(res_path):
        row.update(status="failed", message=summary.get("message") or "no results file")
        return row
    if metrics:
        return _ok(row, metrics)
    try:
        t, signals, attrs, units = read_results(res_path, return_units=True)
        t, signals = uniform_grid(t, signals)
    except (OSError, ValueError, KeyError) as exc:
        row.update(status="failed", message=f"unreadable results.nc: {exc}")
        return row
    try:
        ran = load_config_dict(tomllib.loads(attrs.get("config", "")))
    except (tomllib.TOMLDecodeError, ConfigError) as exc:
        row.update(status="stale", message=f"results carry an unreadable config: {exc}")
        return row
    if _without_evaluation(ran) != _without_evaluation(case.config):
        row.update(status="stale", message="results were run with another configuration; "
                                           "re-run this case")
        return row
    try:
        m = case_metrics(t, signals, case.config, units)
    except (ValueError, KeyError) as exc:
        row.update(status="failed", message=f"evaluation failed: {str(exc).strip(chr(39))}")
        return row
    return _ok(row, m)


def _ok(row: dict[str, Any], metrics: dict[str, Any]) -> dict[str, Any]:
    row.update(metrics)
    row["section_first_span"] = row["section"]["first_span"]
    row["section_last_span"] = row["section"]["last_span"]
    row["status"] = "ok"
    return row


def _mean_spread(values: list[float]) -> tuple[float, float]:
    v = np.array([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if v.size == 0:
        return math.nan, math.nan
    return float(v.mean()), (float(v.std(ddof=1)) if v.size > 1 else math.nan)


def groups(study: Study, rows: list[dict[str, Any]]):
    """(speed, model, its rows) for each combination with rows, in the study's order."""
    for speed in study.params["speeds_kmh"]:
        for model in study.params["models"]:
            group = [r for r in rows if r["speed_kmh"] == speed and r["model"] == model]
            if group:
                yield speed, model, group


def aggregate(study: Study, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (speed, model): mean and spread (SD over the seeds, ddof = 1) of
    each metric over the cases that are ok; ``status`` ``ok`` when all seeds are,
    ``partial`` when some are, ``failed`` when none."""
    out = []
    for speed, model, group in groups(study, rows):
        ok = [r for r in group if r["status"] == "ok"]
        bad = [r for r in group if r["status"] != "ok"]
        agg: dict[str, Any] = {
            "speed_kmh": speed, "model": model,
            "status": "ok" if not bad else ("partial" if ok else "failed"),
            "n_seeds": len(group), "n_ok": len(ok),
            "not_ok": " ".join(f"s{r['seed']}:{r['status']}" for r in bad),
            "spectrum_unit": next((r["spectrum_unit"] for r in ok
                                   if r.get("spectrum_unit")), ""),
        }
        for key in STAT_KEYS + PEAK_KEYS + ("wall_time_s", "steps"):
            agg[key], agg[key + "_spread"] = _mean_spread([r.get(key) for r in ok])
        out.append(agg)
    # paired comparison with the first model, seed by seed, in the other models' rows
    for comp in paired(study, rows):
        agg = next(a for a in out if a["speed_kmh"] == comp["speed_kmh"]
                   and a["model"] == comp["model"])
        agg["paired_ref"] = comp["ref"]
        for key, d in comp["keys"].items():
            for name, col in PAIRED_FIELDS:
                agg[f"{key}_paired_{col}"] = d[name]
    return out


# what each paired column holds: paired_difference's key -> column suffix
PAIRED_FIELDS = (("n", "n"), ("mean_diff", "diff"), ("ci_low", "ci95_low"),
                 ("ci_high", "ci95_high"), ("n_pos", "n_larger"), ("n_neg", "n_smaller"))


def paired(study: Study, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each model against the first of ``study.models`` at each speed, seed by seed over
    the seeds where both cases are ok (:func:`pcsim.metrics.paired_difference`, 95 %
    Student-t interval, sign count).  Returns ``[{speed_kmh, model, ref, seeds,
    keys: {metric: paired_difference(...)}}]``."""
    models = study.params["models"]
    if len(models) < 2:
        return []
    ref = models[0]
    out = []
    for speed in study.params["speeds_kmh"]:
        by_seed = {(r["model"], r["seed"]): r for r in rows
                   if r["speed_kmh"] == speed and r["status"] == "ok"}
        for model in models[1:]:
            seeds = [s for s in study.params["seeds"]
                     if (ref, s) in by_seed and (model, s) in by_seed]
            if not seeds:
                continue
            keys = {}
            for key in PAIRED_KEYS:
                a = [_num(by_seed[(ref, s)].get(key)) for s in seeds]
                b = [_num(by_seed[(model, s)].get(key)) for s in seeds]
                keys[key] = paired_difference(a, b)
            out.append({"speed_kmh": speed, "model": model, "ref": ref, "seeds": seeds,
                        "keys": keys})
    return out


def _num(v: Any) -> float:
    return math.nan if v is None else float(v)


def attribution(study: Study, rows: list[dict[str, Any]], out: str | None = None
                ) -> list[dict[str, Any]]:
    """Source attribution: per speed, the contact-force SD of each excitation path run alone
    (``study.attribution_paths``) and of the full model (``study.attribution_full``, default
    the first model), each the mean over the seeds that are ok, and their quadrature sum
    ``sqrt(sum SD_path^2)``: equal to the full SD when the paths are uncorrelated and act
    independently.

    With ``out`` (the study directory) also, per path, the rest of the full run: the force
    of the full model minus that of the path alone on the same seed, sample by sample over
    the section (by superposition, in a linear -- also time-varying -- system the response
    to every other path, in the full system itself), its SD (``rest``), its correlation
    with the path's force (``corr``) and ``sqrt(SD_path^2 + SD_rest^2) / SD_full``
    (``rest_ratio``), each the mean over the seed pairs.  Returns ``[{speed_kmh, full,
    sd_full, paths: {name: sd}, quadrature, ratio, within_10_percent, rest: {name: {rest,
    corr, rest_ratio, n}}}]``."""
    paths = study.params["attribution_paths"]
    if not paths:
        return []
    full = study.params["attribution_full"] or study.params["models"][0]
    cases = {c.id: c for c in study.cases}
    result = []
    for speed in study.params["speeds_kmh"]:
        ok = {(r["model"], r["seed"]): r for r in rows
              if r["speed_kmh"] == speed and r["status"] == "ok" and r.get("std") is not None}

        def sd(model: str) -> float:
            v = [r["std"] for (m, _), r in ok.items() if m == model]
            return float(np.mean(v)) if v else math.nan
        per = {m: sd(m) for m in paths}
        sd_full = sd(full)
        quad = math.sqrt(sum(x * x for x in per.values())) if all(
            math.isfinite(x) for x in per.values()) else math.nan
        ratio = quad / sd_full if math.isfinite(quad) and sd_full > 0 else math.nan
        entry = {"speed_kmh": speed, "full": full, "sd_full": sd_full, "paths": per,
                 "quadrature": quad, "ratio": ratio,
                 "within_10_percent": bool(abs(ratio - 1.0) <= 0.1)
                 if math.isfinite(ratio) else None, "rest": {}}
        if out is not None:
            for m in paths:
                rest, corr, rr = [], [], []
                for seed in study.params["seeds"]:
                    a, b = ok.get((full, seed)), ok.get((m, seed))
                    if a is None or b is None:
                        continue
                    fa = _section_force(out, a, cases[a["id"]].config)
                    fb = _section_force(out, b, cases[b["id"]].config)
                    n = min(fa.size, fb.size)
                    d = fa[:n] - fb[:n]
                    rest.append(float(d.std()))
                    corr.append(float(np.corrcoef(d, fb[:n])[0, 1]))
                    rr.append(math.hypot(fb[:n].std(), d.std()) / float(fa[:n].std()))
                if rest:
                    entry["rest"][m] = {"rest": float(np.mean(rest)),
                                        "corr": float(np.mean(corr)),
                                        "rest_ratio": float(np.mean(rr)), "n": len(rest)}
        result.append(entry)
    return result


def _section_force(out: str, row: dict[str, Any], cfg: Config) -> np.ndarray:
    t, signals, _ = read_case(os.path.join(out, row["results_file"]))
    return section_force(t, signals, cfg)[2]
