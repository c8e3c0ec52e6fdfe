"""Metrics of one case and their aggregation over the seeds."""

from __future__ import annotations

import math
import os
import tomllib
from typing import Any

import numpy as np

from pcsim.config import ConfigError, load_config_dict
from pcsim.io import read_results, read_summary
from pcsim.metrics import amplitude_spectrum, contact_force_statistics, find_spectral_peaks

from .spec import Case, Study

__all__ = ["STAT_KEYS", "PEAK_KEYS", "aggregate", "evaluate_case", "case_metrics", "spectrum_of"]

STAT_KEYS = ("mean", "std", "max", "min", "stat_max", "stat_min", "loss_percent", "loss_events")
PEAK_KEYS = ("low_peak_hz", "low_peak_amp", "mid_peak_hz", "mid_peak_amp")


def read_case(path: str) -> tuple[np.ndarray, dict, dict]:
    """``read_results`` of a case, on the uniform output grid: the core also stores the
    end time itself, which may lie less than one output interval after the last grid
    point; that sample is dropped (filters and spectra need uniform sampling)."""
    t, signals, attrs = read_results(path)
    if t.size >= 3:
        dt = np.diff(t)
        if abs(dt[-1] - np.median(dt)) > 1e-6 * np.median(dt):
            t = t[:-1]
            signals = {k: v[:-1] for k, v in signals.items()}
    return t, signals, attrs


def evaluation_window(t: np.ndarray, params: dict) -> tuple[float, float]:
    t1 = params["window_end_s"] or float(t[-1])
    return params["window_start_s"], min(t1, float(t[-1]))


def spectrum_of(t: np.ndarray, signals: dict, params: dict, section: str = "study"):
    """The amplitude spectrum of ``study.spectrum_signal`` over the evaluation window
    (``section``: the config section the keys come from, for messages)."""
    name = params["spectrum_signal"]
    if name not in signals:
        raise KeyError(f"{section}.spectrum_signal: signal {name!r} not in the results "
                       f"(available: {', '.join(sorted(signals))})")
    return amplitude_spectrum(t, signals[name], window=evaluation_window(t, params),
                              detrend=params["spectrum_detrend"], taper=params["spectrum_taper"])


def case_metrics(t: np.ndarray, signals: dict, params: dict,
                 section: str = "study") -> dict[str, Any]:
    """Contact-force statistics, main spectral peaks and the low/mid band peaks of a run
    (``section``: where the evaluation keys come from, "study" or "sweep", for messages)."""
    name = params["force_signal"]
    if name not in signals:
        raise KeyError(f"{section}.force_signal: signal {name!r} not in the results "
                       f"(available: {', '.join(sorted(signals))})")
    window = evaluation_window(t, params)
    stats = contact_force_statistics(t, signals[name], window=window,
                                     lowpass_hz=params["lowpass_hz"] or None,
                                     threshold=params["loss_threshold_N"])
    out: dict[str, Any] = {k: stats[k] for k in STAT_KEYS}
    out["window"] = list(window)
    spec = spectrum_of(t, signals, params, section)
    prom = params["peak_prominence"]
    out["peaks"] = [[p.frequency, p.value] for p in
                    find_spectral_peaks(spec, fmax=params["spectrum_fmax_hz"], prominence=prom,
                                        n=params["n_peaks"])]
    for band in ("low", "mid"):
        lo, hi = params[f"{band}_peak_band_hz"]
        found = find_spectral_peaks(spec, fmin=lo, fmax=hi, prominence=prom, n=1)
        out[f"{band}_peak_hz"] = found[0].frequency if found else math.nan
        out[f"{band}_peak_amp"] = found[0].value if found else math.nan
    out["spectrum"] = spec.describe()
    return out


def evaluate_case(study: Study, case: Case, case_dir: str) -> dict[str, Any]:
    """Everything the tables need about one case, from its directory.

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
    try:
        t, signals, attrs = read_case(res_path)
    except (OSError, ValueError, KeyError) as exc:
        row.update(status="failed", message=f"unreadable results.nc: {exc}")
        return row
    try:
        ran = load_config_dict(tomllib.loads(attrs.get("config", "")))
    except (tomllib.TOMLDecodeError, ConfigError) as exc:
        row.update(status="stale", message=f"results carry an unreadable config: {exc}")
        return row
    if ran != case.config:
        row.update(status="stale", message="results were run with another configuration; "
                                           "re-run this case")
        return row
    try:
        row.update(case_metrics(t, signals, study.params))
    except (ValueError, KeyError) as exc:
        row.update(status="failed", message=f"evaluation failed: {exc}")
        return row
    row["status"] = "ok"
    return row


def _mean_spread(values: list[float]) -> tuple[float, float]:
    v = np.array([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if v.size == 0:
        return math.nan, math.nan
    return float(v.mean()), (float(v.std(ddof=1)) if v.size > 1 else math.nan)


def aggregate(study: Study, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (speed, model): mean and spread (SD over the seeds, ddof = 1) of
    each metric over the cases that are ok; ``status`` ``ok`` when all seeds are,
    ``partial`` when some are, ``failed`` when none."""
    out = []
    for speed in study.params["speeds_kmh"]:
        for model in study.params["models"]:
            group = [r for r in rows if r["speed_kmh"] == speed and r["model"] == model]
            if not group:
                continue
            ok = [r for r in group if r["status"] == "ok"]
            bad = [r for r in group if r["status"] != "ok"]
            agg: dict[str, Any] = {
                "speed_kmh": speed, "model": model,
                "status": "ok" if not bad else ("partial" if ok else "failed"),
                "n_seeds": len(group), "n_ok": len(ok),
                "not_ok": " ".join(f"s{r['seed']}:{r['status']}" for r in bad),
            }
            for key in STAT_KEYS + PEAK_KEYS + ("wall_time_s", "steps"):
                agg[key], agg[key + "_spread"] = _mean_spread([r.get(key) for r in ok])
            out.append(agg)
    return out
